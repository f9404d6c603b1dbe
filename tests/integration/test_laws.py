"""A control law that fails while it runs is a bad input: the arm is stopped and the law
named (/diagnostics, the log, the swing's outcome). The graph in one process, through
twokpi's pytest plugin; the laws are tests/support/badlaws.py, named as module:Class."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from twokpi.core.safety import ABORTED
from twokpi.nodes.health import ERROR
from twokpi.testing import spin_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Arm joint speed (rad/s) under which the arm counts as stopped; the pendulum hanging
#: from it still moves it a little through the velocity loop.
STOPPED = 0.05


def _arm_speed(graph) -> float:
    sim = graph.nodes["sim"]
    _, qd = sim.plant.true_state()
    return float(np.max(np.abs(qd[: len(sim.model.actuated_names)])))


def test_a_pendulum_law_that_raises_aborts_the_swing_and_stops_the_arm(twokpi_graph):
    law = "badlaws:RaisesWhenTracking"
    graph = twokpi_graph({"pendulum_controller": {"law": law}})
    out = graph.swing("swing_up", start_delay=0.3)
    pc = graph.nodes["pendulum_controller"]
    why = (f"pendulum law {law!r} raised ZeroDivisionError: the user's law divided by "
           "zero")
    assert not out["success"], out
    assert pc.law_fault == why
    assert pc.mode == ABORTED
    assert pc.health.level == ERROR and why in pc.health.message
    assert _arm_speed(graph) < STOPPED
    assert graph.nodes["sim"].drive.fault == ""  # stopped by the controllers, not braked


def test_a_pendulum_law_that_fails_as_it_takes_over_after_an_abort_stops_the_arm(
        twokpi_graph):
    """An emergency stop, then /reset: the pendulum controller settles the pendulum with
    a fresh law, whose first step raises; it holds the damper's set-point for that
    instant, then aborts for good."""
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    law = "badlaws:RaisesAfterReset"
    graph = twokpi_graph({"pendulum_controller": {"law": law}})
    pc = graph.nodes["pendulum_controller"]
    caller = Node("law_test_caller", context=graph.context)
    graph.executor.add_node(caller)

    def call(service: str) -> None:
        client = caller.create_client(Trigger, service)
        spin_until(graph.executor, client.service_is_ready, 30.0, service)
        answer = client.call_async(Trigger.Request())
        spin_until(graph.executor, answer.done, 30.0, f"an answer from {service}")
        assert answer.result().success, answer.result().message

    try:
        spin_until(graph.executor, lambda: pc.mode == "idle_down", 60.0, "idle_down")
        call("/emergency_stop")
        # judged at a control instant: not released before that
        spin_until(graph.executor, lambda: pc.mode == ABORTED, 60.0, "the abort")
        call("/reset")
        spin_until(graph.executor, lambda: pc.law_fault, 120.0, "the law's failure")
    finally:
        graph.executor.remove_node(caller)
        caller.destroy_node()
    assert pc.law_fault == (f"pendulum law {law!r} raised RuntimeError: the user's law "
                            "lost its state")
    spin_until(graph.executor, lambda: pc.mode == ABORTED, 10.0, "the abort")
    assert pc.supervisor.reason == pc.law_fault
    assert pc.health.level == ERROR and law in pc.health.message


def test_a_velocity_loop_that_returns_nan_stops_the_arm_named(twokpi_graph):
    loop = "badlaws:NanWhenMoving"
    graph = twokpi_graph({"joint_controller": {"velocity_loop": loop}})
    out = graph.swing("swing_up", start_delay=0.3)
    jc = graph.nodes["joint_controller"]
    assert not out["success"], out
    assert jc.instants.law_fault.startswith(
        f"velocity loop {loop!r} returned values that are not finite: [nan, nan, nan]")
    assert jc.instants.stop.engaged and jc.stop_reason.endswith(
        "arm stopped (restart the joint controller)")
    assert jc.health.level == ERROR and loop in jc.health.message
    assert f"joint_controller: velocity loop {loop!r}" in out["message"]
    assert _arm_speed(graph) < STOPPED
    assert graph.nodes["sim"].drive.fault == ""  # every command it sent was finite


@pytest.mark.parametrize("script, parameter", [
    ("twokpi-pendulum-controller", "law"), ("twokpi-joint-controller", "velocity_loop")])
def test_an_unknown_law_stops_the_node_at_start_up_in_one_line(ros_env, script, parameter):
    path = Path(sys.executable).parent / script
    bad = subprocess.run([str(path), "--ros-args", "-p", f"{parameter}:=pid"], text=True,
                         capture_output=True, env=ros_env, timeout=60)
    assert bad.returncode == 2, bad.stderr
    (line,) = bad.stderr.strip().splitlines()
    assert f"parameter '{parameter}' of node" in line and "'pid': choose one of paper" in line
