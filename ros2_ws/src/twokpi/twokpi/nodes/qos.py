"""The QoS profiles of the graph's topics (one place, so both ends always agree).

STREAM is for the periodic data (measurements, set-points, commands): reliable, with
a history long enough (4 s at 250 Hz) that a subscriber that falls behind for a
while, the recorder under CPU load above all, catches up instead of losing samples.
LATCHED is for data published once that late joiners must still get.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
