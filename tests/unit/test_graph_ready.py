"""What the graph script waits for before it starts the physics: the graph's own
subscriptions and the recorder's, each by its node, and every subscription the ROS graph
shows on a periodic stream matched by the stream's writer (real rclpy nodes over real
DDS, no graph started)."""

from __future__ import annotations

import time

import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from twokpi.nodes.qos import STREAM
from twokpi_bringup.graph import Graph

pytestmark = pytest.mark.ros

#: A reader that cannot match a volatile writer: it asks for the past.
INCOMPATIBLE = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def _seen(probe: Node, topic: str, subscriptions: int) -> None:
    deadline = time.monotonic() + 30.0
    while probe.count_subscribers(topic) < subscriptions:
        assert time.monotonic() < deadline, f"the subscriptions of {topic} never showed"
        time.sleep(0.02)


def _missing(graph: Graph, probe: Node, topic: str) -> list[str]:
    """What the graph still misses of `topic`'s subscriptions."""
    client = probe.create_client(Trigger, "/unused")
    return [m for m in graph._missing(probe, client, set())
            if m.endswith(f" {topic}") and "subscri" in m]


def test_every_matchable_subscription_of_a_stream_is_waited_for(own_domain, ros_context):
    graph = Graph(mode="lockstep", record="r")
    node = Node("stand_in", context=ros_context)
    probe = Node("ready_probe", context=ros_context)
    node.create_publisher(JointState, "/joint_states", STREAM)
    assert dict(graph._stream_subscribers(probe))["/joint_states"] == 0
    for _ in range(4):  # a view, a test's probe...
        node.create_subscription(JointState, "/joint_states", lambda _: None, STREAM)
    node.create_subscription(JointState, "/joint_states", lambda _: None, INCOMPATIBLE)
    _seen(probe, "/joint_states", 5)
    needs = dict(graph._stream_subscribers(probe))
    assert needs["/joint_states"] == 4  # the incompatible one can never match
    assert needs["/encoders"] == 0


def test_nobody_elses_subscription_stands_in_for_the_graphs_or_the_recorders(
        own_domain, ros_context):
    """Subscriptions enough in number, a probe's, leave both missing; the two
    controllers' and the recorder's own, reliable, complete them."""
    graph = Graph(mode="lockstep", record="r")
    probe = Node("ready_probe", context=ros_context)
    stand_in = Node("stand_in", context=ros_context)
    for _ in range(4):
        stand_in.create_subscription(JointState, "/joint_states", lambda _: None, STREAM)
    _seen(probe, "/joint_states", 4)
    assert _missing(graph, probe, "/joint_states") == [
        "subscribers of /joint_states", "the recorder's subscription of /joint_states"]
    nodes = [Node(name, context=ros_context) for name in
             ("pendulum_controller", "joint_controller", "recorder_subscriptions")]
    for n in nodes[:2]:
        n.create_subscription(JointState, "/joint_states", lambda _: None, STREAM)
    # The recorder's best-effort reader (its sim-time follower of /clock) records nothing.
    nodes[2].create_subscription(JointState, "/joint_states", lambda _: None, BEST_EFFORT)
    _seen(probe, "/joint_states", 7)
    assert _missing(graph, probe, "/joint_states") == [
        "the recorder's subscription of /joint_states"]
    nodes[2].create_subscription(JointState, "/joint_states", lambda _: None, STREAM)
    _seen(probe, "/joint_states", 8)
    assert _missing(graph, probe, "/joint_states") == []
    assert _missing(Graph(mode="lockstep"), probe, "/joint_states") == []
