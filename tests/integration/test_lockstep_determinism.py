"""Lockstep runs are deterministic: two runs of the graph, the same /joint_states.

The graph runs twice as separate processes (lockstep simulator, recorded), from a
pendulum released off its hanging rest so that every node has work to do (the
pendulum controller damps the swing through the arm). Each run is stopped once the
probe has seen SIM_S of sim time; the two bags must hold the same /joint_states
(stamps, angles and velocities, bit for bit) over that span. A third run with the
control chain in one process (twokpi-container) must hold them too: process grouping
is a deployment choice, not a change of the computation.
"""

from __future__ import annotations

import pytest
import rclpy
from twokpi.nodes.runner import ended_cleanly
from twokpi_bringup.graph import Graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Sim seconds compared (750 measurements: 250 control instants).
SIM_S = 3.0
RELEASED = ["-p", "initial_phi:=[0.25, -0.15]"]


CHAIN = (("sim", "derivator", "pendulum_controller", "joint_controller"),)


def _run(bags, name: str, groups=()) -> list[tuple]:
    from mcap_ros2.reader import read_ros2_messages
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from twokpi.nodes.convert import stamp_to_ns
    from twokpi.nodes.qos import STREAM
    from twokpi.nodes.runner import make_executor

    graph = Graph(mode="lockstep", record=name, bag_dir=bags, log_dir=bags / f"{name}-logs",
                  overrides={"sim": RELEASED}, groups=groups)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    newest = {"ns": -1}
    try:
        graph.start()
        probe = Node("determinism_probe", context=context)
        probe.create_subscription(
            JointState, "/joint_states",
            lambda m: newest.update(ns=max(newest["ns"], stamp_to_ns(m.header.stamp))), STREAM)
        executor = make_executor(context)
        executor.add_node(probe)
        graph.wait_ready(context, timeout=90.0)
        while newest["ns"] < SIM_S * 1e9:
            assert not graph.dead(), graph.dead()
            executor.spin_once(timeout_sec=0.1)
        executor.remove_node(probe)
        executor.shutdown()
        probe.destroy_node()
    finally:
        codes = graph.stop()
        context.try_shutdown()
    assert all(ended_cleanly(c) for c in codes.values()), codes
    return [(stamp_to_ns(m.ros_msg.header.stamp), tuple(m.ros_msg.position),
             tuple(m.ros_msg.velocity))
            for m in read_ros2_messages(str(next((bags / name).glob("*.mcap"))),
                                        topics=["/joint_states"])
            if stamp_to_ns(m.ros_msg.header.stamp) <= SIM_S * 1e9]


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    return sorted(_run(tmp_path_factory.mktemp("bags"), "first"))


def _assert_same(first, other):
    n = int(SIM_S / 0.004) + 1
    assert [s for s, _, _ in first] == [i * 4_000_000 for i in range(n)]
    assert first[-1][1] != first[0][1]  # the arm and pendulum moved
    diverged = next((i for i, (a, b) in enumerate(zip(first, other)) if a != b), None)
    assert diverged is None, (f"runs differ from t = {first[diverged][0] / 1e9:.3f} s: "
                              f"{first[diverged]} vs {other[diverged]}")
    assert len(first) == len(other)


def test_two_lockstep_runs_record_the_same_joint_states(first, tmp_path):
    _assert_same(first, sorted(_run(tmp_path, "second")))


def test_the_chain_in_one_process_records_the_same_joint_states(first, tmp_path):
    _assert_same(first, sorted(_run(tmp_path, "grouped", groups=CHAIN)))
