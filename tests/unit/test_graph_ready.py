"""What the graph script waits for before it starts the physics: every subscription the
ROS graph shows on a periodic stream, matched by the stream's writer (real rclpy nodes
over real DDS, no graph started)."""

from __future__ import annotations

import time

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from twokpi.nodes.qos import STREAM
from twokpi_bringup.graph import Graph

pytestmark = pytest.mark.ros

#: A reader that cannot match a volatile writer: it asks for the past.
INCOMPATIBLE = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          reliability=ReliabilityPolicy.RELIABLE)


def _needs(graph: Graph, probe: Node, subscriptions: int) -> dict[str, int]:
    """The graph's needs, once `probe` sees `subscriptions` of /joint_states."""
    deadline = time.monotonic() + 30.0
    while probe.count_subscribers("/joint_states") < subscriptions:
        assert time.monotonic() < deadline, "the subscriptions never showed in the graph"
        time.sleep(0.02)
    return dict(graph._stream_subscribers(probe))


def test_every_matchable_subscription_of_a_stream_is_waited_for(own_domain, ros_context):
    graph = Graph(mode="lockstep", record="r")
    node = Node("stand_in", context=ros_context)
    probe = Node("ready_probe", context=ros_context)
    node.create_publisher(JointState, "/joint_states", STREAM)
    own = 2 + 1  # the two controllers' and the recorder's
    assert _needs(graph, probe, 0)["/joint_states"] == own
    for _ in range(own + 1):  # a view, a test's probe...: one more than the graph's own
        node.create_subscription(JointState, "/joint_states", lambda _: None, STREAM)
    node.create_subscription(JointState, "/joint_states", lambda _: None, INCOMPATIBLE)
    needs = _needs(graph, probe, own + 2)
    assert needs["/joint_states"] == own + 1  # the incompatible one can never match
    assert needs["/encoders"] == own  # no subscription seen there: the graph's own
