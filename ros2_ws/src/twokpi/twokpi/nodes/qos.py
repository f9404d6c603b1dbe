"""The QoS profiles of the graph's topics (one place, so both ends always agree).

STREAM is for the periodic data (measurements, set-points, commands): reliable, with
a history long enough (4 s at 250 Hz) that a subscriber that falls behind for a
while, the recorder under CPU load above all, catches up instead of losing samples.
CHAIN_INPUT is how the control chain's own nodes read the measurement streams
(/encoders, /joint_states): the same reliable delivery, but only the newest samples are
kept (40 ms at 250 Hz). A node that was held up (frozen, starved) resumes on fresh data
instead of working through a backlog of seconds that every check would refuse as past,
and whose processing delayed the chain by tens of milliseconds (a derivator resumed
after a 4 s freeze tripped the drive). In lockstep the simulator waits for each command,
so no more than a few samples are ever in flight and nothing is dropped. The commands
(set-points, efforts) keep the deep queue: the history of a topic is shared by all its
writers, and a flood from a second publisher must not push the genuine command out
before it is taken.
LATCHED is for data published once that late joiners must still get. EVENTS is for
state changes published when they happen: latched too, and deep enough that a
subscriber that is slow to take them still sees every step of a quick sequence.
DIAGNOSTICS is /diagnostics as the nodes write it: reliable and transient-local, so a
reader that asks for transient-local (the graph script's wait for ready) gets each node's
current state when it joins, not at the node's next status a second later, and deep
enough for a burst of changes; a volatile reader (rqt_runtime_monitor, the view) is
served as by any /diagnostics.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
CHAIN_INPUT = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                    reliability=ReliabilityPolicy.RELIABLE)
DIAGNOSTICS = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
