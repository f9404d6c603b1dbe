"""The DDS defaults every twokpi entry point applies before rclpy starts.

Fast DDS discovery multicasts on every interface unless told otherwise. The stack is
meant to run on one machine (or one container network) by default, so discovery stays
on loopback unless the user has chosen a range: `ROS_AUTOMATIC_DISCOVERY_RANGE` set to
anything (SUBNET, SYSTEM_DEFAULT, ...) is left alone, which is how a user points the
graph at other hosts on purpose.
"""

import os

DEFAULT_DISCOVERY_RANGE = "LOCALHOST"


def apply_ros_defaults() -> None:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless the user has set it."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DEFAULT_DISCOVERY_RANGE)
