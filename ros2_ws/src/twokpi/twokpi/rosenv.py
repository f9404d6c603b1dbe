"""The DDS defaults every twokpi entry point applies before rclpy starts.

Fast DDS discovery multicasts on every interface unless told otherwise. The stack is
meant to run on one machine (or one container network) by default, so discovery stays
on loopback unless the user has chosen a range: `ROS_AUTOMATIC_DISCOVERY_RANGE` set to
anything (SUBNET, SYSTEM_DEFAULT, ...) is left alone, which is how a user points the
graph at other hosts on purpose.
"""

import os

DEFAULT_DISCOVERY_RANGE = "LOCALHOST"


def discovery_stays_here(env=os.environ, own_peers: bool = False) -> bool:
    """Whether discovery reaches this machine's participants only: loopback range and no
    static peers, except the hosts a graph made itself (`own_peers`, --hosts)."""
    local = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", DEFAULT_DISCOVERY_RANGE) in (
        "LOCALHOST", "OFF")
    return local and (own_peers or not env.get("ROS_STATIC_PEERS"))


def apply_ros_defaults() -> None:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless the user has set it."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DEFAULT_DISCOVERY_RANGE)
