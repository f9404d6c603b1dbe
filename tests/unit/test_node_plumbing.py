"""The plain parts of the ROS shell: message conversions, input checks, parameters."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from twokpi.core.reference import JOINT_FIELDS, VECTOR_FIELDS, Reference
from twokpi.nodes.convert import (
    joint_state,
    msg_to_reference,
    ns_to_stamp,
    reference_to_msg,
    stamp_to_ns,
)
from twokpi.nodes.params import overrides_from_yaml
from twokpi.nodes.runner import _user_ros_args
from twokpi.nodes.validation import check_joint_array
from twokpi_bringup import params_file

NAMES = ["theta1", "theta2", "theta3"]


def _reference(n=7) -> Reference:
    rng = np.random.default_rng(3)
    vec = {k: rng.normal(size=(n, 3)) for k in VECTOR_FIELDS}
    joints = {k: rng.normal(size=(n, 5)) for k in JOINT_FIELDS}
    return Reference(
        maneuver="swing_up", sample_period=0.002, radius=0.35, l_h=0.35, g=9.81,
        t_c=(0.78,), s_c=0.63, t=np.arange(n) * 0.002, s_r_dot=rng.normal(size=n),
        joint_names=("theta1", "theta2", "theta3", "phi1", "phi2"),
        effort_joint_names=tuple(NAMES), effort=rng.normal(size=(n, 3)), **vec, **joints)


def test_reference_message_round_trip_is_exact():
    ref = _reference()
    back, start_ns = msg_to_reference(reference_to_msg(ref, 1_234_000_000, 1_000_000_000))
    assert start_ns == 1_234_000_000
    for name in VECTOR_FIELDS + JOINT_FIELDS + ("t", "s_r_dot", "effort"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ref, name))
    assert back.t_c == ref.t_c and back.joint_names == ref.joint_names


def test_reference_message_with_wrong_field_size_is_rejected():
    msg = reference_to_msg(_reference(), 0, 0)
    msg.h = msg.h[:-1]
    with pytest.raises(ValueError, match="expected 7 x 3"):
        msg_to_reference(msg)


def test_stamps_are_exact_nanoseconds():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        assert stamp_to_ns(ns_to_stamp(ns)) == ns


def _js(names, effort, stamp_ns=10_000_000) -> JointState:
    return joint_state(names, stamp_ns, effort=np.asarray(effort, dtype=float))


def test_joint_array_is_reordered_to_the_expected_names():
    values, code, _ = check_joint_array(_js(["theta3", "theta1", "theta2"], [3, 1, 2]),
                                        NAMES, "effort", now_ns=10_000_000)
    assert code == "" and values.tolist() == [1, 2, 3]


@pytest.mark.parametrize("msg, code", [
    (_js(["theta1", "theta2"], [1, 2]), "names"),
    (_js(["theta1", "theta2", "theta2"], [1, 2, 3]), "names"),
    (_js(["theta1", "theta2", "elbow"], [1, 2, 3]), "names"),
    (_js(NAMES, [1, math.nan, 3]), "nonfinite"),
    (_js(NAMES, [1, math.inf, 3]), "nonfinite"),
    (_js(NAMES, [1, 2, 3], stamp_ns=500_000_000), "future"),
    (_js(NAMES, [1, 2, 3], stamp_ns=0), "past"),
])
def test_bad_joint_arrays_are_rejected_with_their_reason(msg, code):
    if code == "past":
        values, got, why = check_joint_array(msg, NAMES, "effort", now_ns=5_000_000_000)
    else:
        values, got, why = check_joint_array(msg, NAMES, "effort", now_ns=10_000_000)
    assert values is None and got == code and why


def test_joint_array_of_wrong_length_is_rejected():
    msg = _js(NAMES, [1, 2, 3])
    msg.effort = [1.0, 2.0]
    values, code, _ = check_joint_array(msg, NAMES, "effort", now_ns=None)
    assert values is None and code == "length"


def test_yaml_overrides_merge_the_wildcard_section_under_the_node_section():
    params = {p.name: p.value for p in overrides_from_yaml(params_file(), "sim")}
    assert params["use_sim_time"] is True
    assert params["mode"] == "lockstep"
    assert params["physics_dt"] == pytest.approx(0.001)


def test_user_ros_args_are_collected_after_each_ros_args_flag():
    argv = ["prog", "--ros-args", "-p", "a:=1", "--", "--other", "--ros-args", "-r", "x:=y"]
    assert _user_ros_args(argv) == ["-p", "a:=1", "-r", "x:=y"]


def test_bare_parameter_overrides_are_qualified_with_the_node_name():
    argv = ["prog", "--ros-args", "-p", "mode:=realtime", "-p", "other:b:=2"]
    assert _user_ros_args(argv, "sim") == ["-p", "sim:mode:=realtime", "-p", "other:b:=2"]
    remapped = ["prog", "--ros-args", "-r", "__node:=sim2", "--param", "mode:=realtime"]
    assert _user_ros_args(remapped, "sim")[-1] == "sim2:mode:=realtime"


def test_command_line_parameter_beats_the_parameters_file(ros_env):
    """What a user types after --ros-args -p wins over the graph's YAML."""
    import subprocess
    import sys

    code = ("import sys, rclpy; from rclpy.node import Node;"
            "from twokpi.nodes.runner import parse_node_args;"
            "_, a = parse_node_args('t', 'sim', 'd', sys.argv);"
            "c = rclpy.context.Context(); rclpy.init(args=a, context=c);"
            "n = Node('sim', context=c); n.declare_parameter('mode', '');"
            "print(n.get_parameter('mode').value)")
    out = subprocess.run([sys.executable, "-c", code, "--ros-args", "-p", "mode:=realtime"],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "realtime", out.stderr


def test_node_scripts_spin_with_the_executor_asked_for(ros_env):
    """TWOKPI_EXECUTOR picks the executor; a bad value is a one-line error, exit code 2."""
    import subprocess
    import sys

    code = ("import os, rclpy; from twokpi.nodes.runner import make_executor;"
            "c = rclpy.context.Context(); rclpy.init(context=c);"
            "print(type(make_executor(c)).__name__)")
    for choice, name in (("events", "EventsExecutor"), ("single", "SingleThreadedExecutor")):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env={**ros_env, "TWOKPI_EXECUTOR": choice}, timeout=60)
        assert out.stdout.strip() == name, out.stderr
    script = Path(sys.executable).parent / "twokpi-derivator"
    bad = subprocess.run([str(script)], text=True,
                         capture_output=True, env={**ros_env, "TWOKPI_EXECUTOR": "fast"},
                         timeout=60)
    assert bad.returncode == 2, bad.stderr
    assert "TWOKPI_EXECUTOR='fast': expected one of events, single" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_stopping_node_handles_what_it_had_received_and_its_timers_stop(
        own_domain, ros_context):
    """runner.drain_inputs, as a node script runs it once told to stop: every message
    acknowledged to the node before, after the events executor let go of it, is handled
    in order; its timers fire no more, so the drain ends with the queue."""
    from rclpy.duration import Duration
    from rclpy.node import Node
    from std_msgs.msg import UInt32
    from twokpi.nodes.qos import CHAIN_INPUT
    from twokpi.nodes.runner import drain_inputs, make_executor

    node, sender = Node("drained", context=ros_context), Node("sender", context=ros_context)
    got, fired = [], []
    sub = node.create_subscription(UInt32, "/drained", lambda m: got.append(m.data),
                                   CHAIN_INPUT)
    node.create_timer(0.001, lambda: fired.append(None))
    pub = sender.create_publisher(UInt32, "/drained", CHAIN_INPUT)
    executor = make_executor(ros_context)
    executor.add_node(node)
    while not (fired and pub.get_subscription_count() and sub.get_publisher_count()):
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)
    executor.shutdown(timeout_sec=1.0)
    for i in range(CHAIN_INPUT.depth):
        pub.publish(UInt32(data=i))
    assert pub.wait_for_all_acked(Duration(seconds=30))
    before = len(fired)
    drain_inputs([node], ros_context)
    assert got == list(range(CHAIN_INPUT.depth))
    assert len(fired) == before and all(t.is_canceled() for t in node.timers)


def test_a_teardown_that_hangs_holding_the_gil_is_cut_by_its_limit():
    """limit_teardown ends a process stuck in native code with the GIL held (as rclpy's
    destroy_node once in some thousand stops), which no Python thread could: the exit
    status says so, and counts as a clean stop; any other death does not."""
    import subprocess
    import sys

    from twokpi.nodes.runner import TEARDOWN_CUT, ended_cleanly

    code = ("import ctypes; from twokpi.nodes.runner import limit_teardown;"
            "limit_teardown(0.2); ctypes.PyDLL(None).sleep(60)")  # PyDLL keeps the GIL
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=30)
    assert out.returncode == TEARDOWN_CUT, out
    assert ended_cleanly(out.returncode) and ended_cleanly(0)
    assert not any(ended_cleanly(c) for c in (1, 2, -9, -15))


def test_the_graph_names_a_node_whose_teardown_was_cut_and_counts_it_clean(capsys):
    """A node stand-in whose teardown, begun at its SIGINT, hangs holding the GIL: the
    graph's stop gets TEARDOWN_CUT within the limit, not its 20 s kill, and says so."""
    import subprocess
    import sys

    from twokpi.nodes.runner import TEARDOWN_CUT
    from twokpi_bringup.graph import Graph

    code = ("import ctypes, signal, time; from twokpi.nodes.runner import limit_teardown;"
            "signal.signal(signal.SIGINT,"
            " lambda *_: (limit_teardown(0.2), ctypes.PyDLL(None).sleep(60)));"
            "print('spinning', flush=True); time.sleep(60)")
    node = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert node.stdout.readline() == "spinning\n"
    graph = Graph(groups=())
    graph.procs = {"sim": node}
    assert graph.stop(timeout=20.0) == {"sim": TEARDOWN_CUT}
    assert "sim: rcl's teardown of the node hung after its work was done" in \
        capsys.readouterr().err


def test_joint_controller_refuses_an_unknown_velocity_loop_at_start_up(ros_env):
    """velocity_loop is checked before the node runs: one line naming the choices, exit 2;
    both known loops start."""
    import subprocess
    import sys

    script = Path(sys.executable).parent / "twokpi-joint-controller"
    bad = subprocess.run([str(script), "--ros-args", "-p", "velocity_loop:=pid"], text=True,
                         capture_output=True, env=ros_env, timeout=60)
    assert bad.returncode == 2, bad.stderr
    assert ("parameter 'velocity_loop' of node 'joint_controller': unknown velocity loop "
            "'pid': choose one of paper, robust") in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "Traceback" not in bad.stderr
    code = ("import rclpy; from twokpi.nodes.joint_controller import JointControllerNode;"
            "from twokpi_bringup import params_file;"
            "c = rclpy.context.Context();"
            "rclpy.init(args=['--ros-args', '--params-file', str(params_file()), '-p',"
            " 'joint_controller:velocity_loop:=' + name], context=c);"
            "n = JointControllerNode(context=c); print(type(n.law).__name__); n.close()")
    for name, cls in (("paper", "JointVelocityController"),
                      ("robust", "RobustVelocityController")):
        out = subprocess.run([sys.executable, "-c", f"name = {name!r}; " + code], text=True,
                             capture_output=True, env=ros_env, timeout=60)
        assert out.stdout.strip().endswith(cls), out.stderr


def test_graph_reports_the_velocity_loop_it_starts_the_joint_controller_with():
    import yaml
    from twokpi_bringup.graph import Graph

    yaml_value = yaml.safe_load(params_file().read_text())["joint_controller"][
        "ros__parameters"]["velocity_loop"]
    assert Graph().parameter("joint_controller", "velocity_loop") == yaml_value
    graph = Graph(overrides={"joint_controller": ["-p", "velocity_loop:=paper"]})
    assert graph.parameter("joint_controller", "velocity_loop") == "paper"
    assert "velocity_loop:=paper" in " ".join(graph.command("twokpi-joint-controller",
                                                            "joint_controller"))


def test_graph_gives_the_joint_controller_the_simulators_mode():
    from twokpi_bringup.graph import Graph

    for mode in ("lockstep", "realtime"):
        for executable, node in (("twokpi-joint-controller", "joint_controller"),
                                 ("twokpi-sim", "sim")):
            assert f"mode:={mode}" in Graph(mode=mode).command(executable, node)
    yaml_value = {p.name: p.value for p in overrides_from_yaml(params_file(),
                                                               "joint_controller")}
    # lockstep: the joint controller answers an instant before the simulator stops
    # waiting for it
    sim = {p.name: p.value for p in overrides_from_yaml(params_file(), "sim")}
    assert yaml_value["answer_timeout"] < sim["lockstep_timeout"]
