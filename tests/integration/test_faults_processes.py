"""Faults on the graph as separate processes (lockstep), one after the other:
1. a rogue process publishes on every periodic stream during a hold (and floods the
   command topics): each consumer names it and refuses the topic, the arm is held, and
   once it has left /reset and a swing-up succeed;
2. the derivator is killed (SIGKILL) while the pendulum is held upright, then
   restarted: the fallen pendulum is damped and a new swing-up succeeds;
3. the emergency stop is called while the pendulum is held upright, plans are refused,
   /reset brings the graph back to idle and a plan is accepted again.

One graph run serves every test of this module (about 25 s). What is judged comes
from a probe (tests/support/faultprobe.py): true arm speeds (/ground_truth/joint_states),
the joint controller's torques, the pendulum controller's mode, /diagnostics.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from capabilities import fifo_refused
from faultrun import Run
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.runner import ended_cleanly
from twokpi_bringup.graph import Graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

MODEL = load_robot_model()
#: Arm joint speed (rad/s) under which the arm counts as at rest.
REST_SPEED = 0.15
#: Arm joint speed (rad/s) the held arm stays under once at rest. The pendulum falls
#: and swings on it meanwhile (nothing damps it until the fault is over), and its pull
#: jostles the arm: up to 0.3-0.7 rad/s in the worst runs seen, under 0.15 in most.
HELD_SPEED = 1.0
#: How long the arm must stay under REST_SPEED to count as stopped (ns).
STILL_NS = 200_000_000
#: How long after the fault the held arm is judged (ns). A long outage (the restarted
#: derivator can take 15 s of sim time to be back) leaves the pendulum swinging on the
#: held arm undamped, and its pull can build up (1.5 rad/s once after 13 s).
HELD_NS = 3_000_000_000
#: Rogue messages per /clock tick (at the control instants, 12 ms: the simulator's
#: clock_period) on each command topic: 15 times the genuine rate.
FLOOD = 15
#: (node, input) of every periodic input of the chain: each must name the rogue.
CONSUMERS = [("sim", "/joint_efforts"), ("joint_controller", "/joint_velocity_setpoint"),
             ("joint_controller", "/joint_states"), ("joint_controller", "/encoders"),
             ("derivator", "/encoders"), ("pendulum_controller", "/joint_states")]
#: Hold upright during which a fault is made (sim s): long enough that the fault falls
#: inside it although the probe trails the lockstep simulator (the fault is made at the
#: probe's time; 6 s missed once, the stop coming 4.3 s into the hold). Each fault
#: checks that it did.
HOLD = 10.0
ROGUE = Path(__file__).parents[1] / "support" / "rogue.py"
#: Largest |H - H^r| of a swing-up (m): 12.2 mm at most measured (under the flood 12.2,
#: after the derivator's recovery 10.0; lockstep, so nearly the same on any machine);
#: 20 mm is that and two thirds, where 50 mm passed a swing-up tracked four times worse.
SWING_UP_ERROR = 0.02
#: Largest displacement of an arm joint while a rogue is on the graph (rad), the
#: issue's bound: the arm is stopped (or braked) at once, from rest during a hold.
INTRUDED_DISPLACEMENT = 0.25


def _graph_run(graph: Graph, *steps) -> Run:
    """Start `graph`, run each step on it, stop it (its exit codes on the Run)."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    graph.start()
    try:
        graph.wait_ready(context, timeout=90.0)
        r = Run(context, graph)
        for step in steps:
            step(r)
    finally:
        exit_codes = graph.stop()
    r.exit_codes = exit_codes
    return r


#: The lockstep waits of this graph, shorter than the YAML's (answer_timeout 2 s, the
#: simulator's lockstep_timeout 5 s, which must exceed it by a quarter, the joint
#: controller's timer period): the rogue's refused commands make the simulator wait out
#: its lockstep_timeout twice, the killed derivator makes the joint controller wait out
#: its answer_timeout once; what is judged does not depend on how long they are.
TIMEOUTS = {"joint_controller": ["-p", "answer_timeout:=1.0"],
            "sim": ["-p", "lockstep_timeout:=2.0"]}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    r = _graph_run(Graph(mode="lockstep", log_dir=tmp_path_factory.mktemp("fault_logs"),
                         overrides=TIMEOUTS),
                   _intrude, _kill_derivator, _restart_derivator, _emergency_stop)
    yield r
    r.context.try_shutdown()


@pytest.fixture(scope="module")
def realtime_intrusion(tmp_path_factory):
    """The rogue of _intrude on a realtime graph (the chain at SCHED_FIFO)."""
    refused = fifo_refused()
    if refused:
        pytest.skip(f"the realtime graph's chain needs SCHED_FIFO: {refused}")
    r = _graph_run(Graph(mode="realtime", fifo=10, log_dir=tmp_path_factory.mktemp("rt_logs")),
                   _intrude)
    yield r
    r.context.try_shutdown()


def _foreign_named(status, topic: str) -> bool:
    return status.values.get(f"foreign {topic}", "").startswith("/rogue (gid ")


def _intrude(r: Run) -> None:
    """A rogue publishes on every periodic stream during a hold, then leaves."""
    r.intruded = r.swing("hold_down", hold_time=HOLD)
    assert r.intruded.response.success, r.intruded.response.message
    start = stamp_to_ns(r.intruded.response.start_time)
    r.spin_until(lambda: r.probe.now_ns >= start + int(0.5 * NS), what="the hold")
    first = len(r.probe.statuses)
    rogue = subprocess.Popen([sys.executable, str(ROGUE), str(FLOOD)], env=dict(os.environ),
                             stdout=subprocess.PIPE, text=True)
    try:
        assert rogue.stdout.readline().strip() == "rogue up"
        r.t_intrusion = r.probe.now_ns  # the probe may lag the simulator: a lower bound
        r.spin_until(lambda: all(any(s.name == n and _foreign_named(s, t)
                                     for s in r.probe.statuses[first:])
                                 for n, t in CONSUMERS), timeout=30.0, what="the rogue named")
        # Until the drive has braked: no effort is taken, and a lockstep simulator waits
        # lockstep_timeout for the one it needs before it faults.
        r.spin_until(lambda: any(s.name == "sim" and "drive fault" in s.message
                                 for s in r.probe.statuses[first:]),
                     timeout=30.0, what="the drive fault")
    finally:
        rogue.send_signal(signal.SIGINT)
        out = rogue.communicate(timeout=20)[0].splitlines()
    r.rogue_matched = {line.split()[1]: float(line.split()[2])
                       for line in out if line.startswith("matched ")}
    r.rogue_sent = int(out[-1].split()[-1])
    r.spin_until(lambda: not any(f"foreign {t}" in r.probe.latest(n) for n, t in CONSUMERS),
                 timeout=20.0, what="the rogue gone")
    r.intrusion_statuses = r.probe.statuses[first:]
    r.t_rogue_gone = r.probe.now_ns
    # The hold is over once aborted (nothing waits for its planned end); the drive releases
    # only on fresh commands, so /reset once the simulator takes them again.
    r.spin_until(lambda: r.intruded.aborted, timeout=30.0, what="the intruded hold aborted")
    r.spin_until(lambda: int(r.probe.latest("sim").get("drive_last_command_ns", -1))
                 > r.t_rogue_gone, timeout=30.0, what="the commands taken again")
    r.reset_after_intrusion = r.call("/reset")
    r.t_intrusion_reset = r.probe.now_ns
    r.spin_until(lambda: r.probe.mode == "idle_down"
                 and r.probe.modes[-1][0] > r.t_intrusion_reset,
                 timeout=180.0, what="idle_down after the intrusion")
    r.after_intrusion = r.swing("swing_up")
    r.spin_until(lambda: r.after_intrusion.done, what="the swing-up after the intrusion")


def _kill_derivator(r: Run) -> None:
    r.hold = r.swing("hold_up", hold_time=HOLD)
    assert r.hold.response.success, r.hold.response.message
    start = stamp_to_ns(r.hold.response.start_time)
    kill_at = start + int(0.5 * NS)
    r.spin_until(lambda: r.probe.now_ns >= kill_at, what="the hold upright")
    r.graph.procs["derivator"].send_signal(signal.SIGKILL)
    killed_at = r.probe.now_ns  # the probe may lag the simulator: only a lower bound
    r.spin_until(lambda: r.probe.now_ns >= killed_at + int(1.5 * NS), what="after the kill")
    r.t_kill = r.probe.last_joint_state_ns  # the last measurement the derivator gave
    assert start < r.t_kill < start + int((HOLD - 2.0) * NS), "the kill missed the hold"
    r.spin_until(lambda: r.hold.aborted, timeout=30.0, what="the hold aborted")
    # the derivator stays dead for the held arm's judged time at least
    r.spin_until(lambda: r.probe.now_ns >= r.t_kill + HELD_NS, what="the held time")
    r.dead_after_kill = r.graph.dead()
    r.refused_while_dead = r.swing("swing_down").response


def _restart_derivator(r: Run) -> None:
    r.graph.restart("derivator")
    r.t_restart = r.probe.now_ns
    r.spin_until(lambda: r.probe.mode == "idle_down" and r.probe.modes[-1][0] > r.t_restart,
                 timeout=180.0, what="idle_down after the restart")
    r.t_idle = r.probe.now_ns
    r.after = r.swing("swing_up")
    r.spin_until(lambda: r.after.done, timeout=120.0, what="the swing-up after the restart")


def _emergency_stop(r: Run) -> None:
    r.held = r.swing("hold_up", hold_time=HOLD)  # upright after the last swing-up
    assert r.held.response.success, r.held.response.message
    start = stamp_to_ns(r.held.response.start_time)
    stop_at = start + int(0.5 * NS)
    r.spin_until(lambda: r.probe.now_ns >= stop_at, what="the hold upright")
    r.stopped = r.call("/emergency_stop")
    r.spin_until(lambda: any("emergency stop" in s.message
                             for s in r.probe.errors_of("joint_controller")), what="the stop")
    # The control instant of its first stopping command (a status's own stamp is the
    # node's /clock when it was sent, which may trail)
    r.t_stop = next(int(s.values["stopped_since_ns"])
                    for s in r.probe.errors_of("joint_controller")
                    if "emergency stop" in s.message)
    assert start < r.t_stop < start + int((HOLD - 2.0) * NS), "the stop missed the hold"
    # no /reset before the held arm's judged time is over
    r.spin_until(lambda: r.probe.now_ns >= r.t_stop + HELD_NS, what="the held time")
    r.spin_until(lambda: r.held.aborted, timeout=30.0, what="the hold aborted")
    r.refused_while_stopped = r.swing("swing_down").response
    r.released = r.call("/reset")
    r.t_reset = r.probe.now_ns
    r.spin_until(lambda: r.probe.mode == "idle_down" and r.probe.modes[-1][0] > r.t_reset,
                 timeout=180.0, what="idle_down after the reset")
    r.t_idle_after_reset = r.probe.now_ns
    r.released_again = r.call("/reset")
    r.accepted_after_reset = r.swing("swing_up").response


@pytest.mark.parametrize("mode", ["lockstep", pytest.param("realtime", marks=pytest.mark.realtime)])
def test_a_foreign_publisher_is_named_at_once_holds_the_arm_and_leaves_no_trace(mode, request):
    run = request.getfixturevalue("run" if mode == "lockstep" else "realtime_intrusion")
    reports = {}
    for node, topic in CONSUMERS:
        named = next(s for s in run.intrusion_statuses if s.name == node
                     and _foreign_named(s, topic))
        reports[f"{node} {topic}"] = round((named.wall - run.rogue_matched[topic]) * 1e3, 1)
        assert named.level == 2 and "foreign publisher on" in named.message
        assert named.values[f"unconfirmed {topic}"].isdigit()  # counted apart from rejections
    print(f"intruder named (ms after its publisher matched): {reports}; "
          f"rogue sent {run.rogue_sent} per command topic")
    # Nothing of the topics was taken while they were foreign: each consumer's count of
    # accepted messages stands still from its first report of the rogue to its last.
    for node, topic in CONSUMERS:
        named = [s for s in run.intrusion_statuses if s.name == node and _foreign_named(s, topic)]
        counts = {s.values[f"accepted {topic}"] for s in named}
        assert len(counts) == 1, (node, topic, [s.values for s in named])
    # The arm held: slow and near where it was, from the intrusion to the reset.
    speed, _ = run.probe.peaks(run.t_intrusion, run.t_intrusion_reset)
    moved = run.probe.displacement(run.t_intrusion, run.t_intrusion_reset)
    print(f"intrusion: peak arm speeds {speed.round(3)} rad/s, displacement {moved.round(4)} rad")
    assert speed.max() < HELD_SPEED and moved.max() < INTRUDED_DISPLACEMENT
    held = run.intruded.summary()
    assert not held["success"], held
    assert run.reset_after_intrusion.success, run.reset_after_intrusion.message
    out = run.after_intrusion.summary()
    assert out["success"], out
    assert out["max_position_error"]["swing_up"] < SWING_UP_ERROR


def _motion(run, since_ns: int, until_ns: int) -> str:
    """What moved the arm in [since, until]: for the message of a failed rest check."""
    moving = [(round((t - since_ns) / NS, 3), v.round(2).tolist()) for t, v in run.probe.truth
              if since_ns <= t <= until_ns and v.max() >= REST_SPEED]
    return (f"window {(until_ns - since_ns) / NS:.3f} s; moving (s after, |q̇|): "
            f"{moving[:3]} ... {moving[-3:]} ({len(moving)} samples); "
            f"modes {run.probe.modes[-8:]}")


def _assert_stopped_and_held(run, what: str, since_ns: int, until_ns: int) -> None:
    """The arm at rest within 0.5 s of `since_ns` (under REST_SPEED for STILL_NS), then
    held (under HELD_SPEED for HELD_NS), within its limits all along (to `until_ns`)."""
    stopped = run.probe.stop_time(since_ns, until_ns, REST_SPEED, STILL_NS)
    rest = run.probe.rest_time(since_ns, until_ns, REST_SPEED)
    speed, torque = run.probe.peaks(since_ns, until_ns)
    held, _ = run.probe.peaks(since_ns + int((stopped or 0.0) * NS),
                              min(until_ns, since_ns + HELD_NS))
    print(f"{what}: arm at rest after {stopped} s (for good after {rest} s); peak speeds "
          f"{speed} rad/s, then {held} rad/s; torques {torque} N·m")
    assert stopped is not None and stopped < 0.5, _motion(run, since_ns, until_ns)
    assert held.max() < HELD_SPEED, _motion(run, since_ns, until_ns)
    assert np.all(speed < MODEL.velocity_limit) and np.all(torque <= MODEL.effort_limit)


def test_killed_derivator_the_arm_rests_within_half_a_second_and_the_fault_is_reported(run):
    # Judged up to the recovery, which moves the arm: it starts once the derivator is
    # back (the probe may miss its first outputs, matching it anew, hence both)
    back = min(t for t in (run.probe.joint_states_back(run.t_kill),
                           run.probe.first_state_in_mode("damping", run.t_kill))
               if t is not None)
    _assert_stopped_and_held(run, "derivator killed", run.t_kill, back)
    errors = run.probe.errors_of("joint_controller")
    assert any("joint states stale" in s.message for s in errors)
    assert run.dead_after_kill == {"derivator": -signal.SIGKILL}  # the others stayed up
    held = run.hold.summary()  # the first controller to report the fault ends it
    assert not held["success"] and "joint states" in held["message"], held
    assert not run.refused_while_dead.success
    assert "stale_input" in run.refused_while_dead.message


def test_restarted_derivator_the_fallen_pendulum_is_damped_and_a_swing_up_succeeds(run):
    after_restart = [(t, mode) for t, mode in run.probe.modes
                     if run.t_restart <= t <= run.t_idle]
    modes = [mode for _, mode in after_restart]
    back = next(t for t, mode in after_restart if mode == "aborted")
    print(f"derivator restarted: joint states back {(back - run.t_restart) / NS:.2f} s of "
          f"sim time later, then idle_down after {(run.t_idle - back) / NS:.2f} s: {modes}")
    # (a derivator catching up after its restart may lag /clock: stale_input meanwhile)
    recovery = [m for m in modes if m != "stale_input"]
    assert recovery[0] == "aborted" and recovery[-1] == "idle_down"
    assert {"damping", "settling"} <= set(recovery[1:-1]) <= {"aborted", "damping", "settling"}
    assert any("aborted: no joint states for" in s.message
               for s in run.probe.errors_of("pendulum_controller"))
    out = run.after.summary()
    print(f"swing-up after the recovery: max |H - H^r| {out['max_position_error']}")
    assert out["success"], out
    assert out["max_position_error"]["swing_up"] < SWING_UP_ERROR


def test_emergency_stop_rests_the_arm_and_plans_wait_for_reset(run):
    assert run.stopped.success and "emergency stop" in run.stopped.message
    # Judged up to the reset's effect (the damping that follows moves the arm)
    released = run.probe.first_state_in_mode("damping", run.t_stop)
    assert released is not None, "no damping after the reset"
    _assert_stopped_and_held(run, "emergency stop", run.t_stop, released)
    assert any("aborted: emergency stop" in s.message
               for s in run.probe.errors_of("pendulum_controller"))
    held = run.held.summary()
    assert not held["success"], held
    fallen = [s.angle_from_up for s in run.probe.states
              if run.t_stop < stamp_to_ns(s.header.stamp) < released]
    assert max(fallen) > math.radians(30.0)  # the arm at rest, the pendulum fell
    assert not run.refused_while_stopped.success
    assert "emergency stop" in run.refused_while_stopped.message


def test_reset_brings_the_graph_back_to_idle_ready_for_a_plan(run):
    assert run.released.success
    modes = [mode for t, mode in run.probe.modes if run.t_reset <= t <= run.t_idle_after_reset]
    print(f"reset: idle_down after {(run.t_idle_after_reset - run.t_reset) / NS:.2f} s of "
          f"sim time: {modes}")
    assert modes[0] == "damping" and modes[-1] == "idle_down" and "settling" in modes
    assert not run.released_again.success  # nothing left to reset
    assert run.accepted_after_reset.success, run.accepted_after_reset.message


def test_every_node_exits_cleanly_after_the_faults(run):
    assert all(ended_cleanly(c) for c in run.exit_codes.values()), run.exit_codes
    assert set(run.exit_codes) == {"sim", "derivator", "pendulum_controller",
                                   "joint_controller", "planner"}
