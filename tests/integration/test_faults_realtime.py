"""Faults in real time: SIGSTOP and SIGKILL of each node of the control chain during a
hold upright, on `twokpi-graph --mode realtime --respawn` (separate processes).

Judged from ground truth (/ground_truth/joint_states): in the FAULT_WINDOW after the
fault (or until the control chain is back in command of the arm, damping the fallen
pendulum, if that comes first) no arm joint exceeds HELD_SPEED and the arm moves less
than MAX_DISPLACEMENT; the simulator keeps running; the fault is on /diagnostics within
REPORTED_WITHIN of sim time after the last input the reporting node had, by its own
record (the drive's fault for the joint controller, the joint controller's stop for the
nodes upstream of it; the planner is not in the loop during a hold: nothing to report,
the pendulum stays balanced). One graph per node under fault serves both its faults: first
SIGSTOP (the joint controller's for STOP_TIME only, then SIGCONT: the drive stays braked
until /reset, after which a swing-up succeeds), then SIGKILL (the graph respawns the
node; for the derivator: the fallen pendulum is damped to idle_down and a swing-up
succeeds).

Every manoeuvre is judged on its first try, and the drive is never released behind the
test's back: the only /reset is the one the joint controller's freeze asks for, and every
drive trip of the run must be one a fault of the joint controller made. A trip at any
other time (a deadline missed by the live chain) fails the run, saying when.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from capabilities import fifo_refused
from faultrun import Run
from procs import child_pid, process_state
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import NS, stamp_to_ns

pytestmark = [
    pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime,
    # A real-time control loop runs at real-time priority (twokpi-graph's realtime
    # default); without it a busy machine delays the chain past its deadlines.
    pytest.mark.skipif(bool(fifo_refused()), reason=f"the realtime graph's chain needs "
                       f"SCHED_FIFO: {fifo_refused()}"),
]

GRAPH = Path(sys.executable).parent / "twokpi-graph"
EXECUTABLES = {"joint_controller": "twokpi-joint-controller",
               "pendulum_controller": "twokpi-pendulum-controller",
               "derivator": "twokpi-derivator", "planner": "twokpi-planner"}
#: What each node under fault sends the chain (it alone: its silence is the fault).
OUTPUTS = {"joint_controller": "/joint_efforts",
           "pendulum_controller": "/joint_velocity_setpoint",
           "derivator": "/joint_states", "planner": "/reference"}
#: The held arm's limits in the window. Speed: the README's 1 rad/s (0.49 rad/s at most
#: measured, the pendulum's pull on the held arm: docs/faults.md). Travel: the arm is
#: stopped within 48 ms of the fault and then held, which allows a few hundredths of a
#: radian (0.030 rad at most measured, 0.025 with both cores busy); 0.06 rad is twice
#: that, where the README's 0.25 rad would let an arm that drifts on pass.
HELD_SPEED = 1.0            # rad/s
MAX_DISPLACEMENT = 0.06     # rad
FAULT_WINDOW = 4 * NS       # judged after the fault
REPORTED_WITHIN = 50_000_000  # sim ns from the fault to its report
STOP_TIME = 1.0             # wall s the joint controller is frozen before SIGCONT
HOLD = 6.0                  # s upright planned: the fault and its window fall inside
FAULT_AFTER = 1.0           # s into the hold
MODEL = load_robot_model()


def _latency_ms(report: tuple[int, int]) -> float:
    at, last_input = report
    return (at - last_input) / 1e6


def _child_pid(graph: subprocess.Popen, node: str) -> int:
    return child_pid(graph.pid, EXECUTABLES[node])


class Scenario(Run):
    def __init__(self, context, graph, node):
        super().__init__(context)
        self.graph, self.node = graph, node
        self.faults: dict[str, dict] = {}
        self.resets: list[str] = []  # answers of the /reset the test asked for

    def hold_upright(self) -> int:
        """Plan a long hold upright (the pendulum is upright) and wait until the time to
        fault; that time (sim ns)."""
        swing = self.swing("hold_up", hold_time=HOLD)
        assert swing.response.success, f"hold_up refused: {self._why(swing.response.message)}"
        at = stamp_to_ns(swing.response.start_time) + int(FAULT_AFTER * NS)
        self.spin_until(lambda: self.probe.now_ns >= at or swing.aborted,
                        what="the hold upright")
        assert not swing.aborted, f"hold_up aborted before the fault: {self._why(swing.aborted)}"
        self.hold = swing
        return at

    def swing_up(self) -> dict:
        """Swing up (the pendulum hangs at rest); the outcome, the pendulum left upright."""
        out = self.swing_up_succeeds()
        # (the robust velocity loop's mass estimate, identified before the swing, at rest,
        # and whether the joint controller took the plan, whose torques it feeds forward)
        figures = {k: v for k, v in self.probe.latest("joint_controller").items()
                   if k.startswith(("mass_estimate", "accepted /reference", "rejected /reference"))}
        assert out["success"], f"swing-up failed: {self._why(out.get('message') or out)}; " \
                               f"joint controller {figures}"
        self._until(lambda: self.probe.mode in ("idle_up", "idle_down"),
                    "idle after the swing-up")
        assert self.probe.mode == "idle_up", f"fell after the swing-up: {self._why('')}"
        return out

    def reset(self):
        """/reset, asked by the test (the drive braked by the joint controller's freeze)."""
        answer = self.call("/reset")
        self.resets.append(answer.message)
        return answer

    def drive_trips(self) -> list[int]:
        """Sim times of every drive trip of the run, from the simulator's own record."""
        return sorted({int(s.values.get("drive_fault_at_ns", -1)) for s in self.probe.statuses
                       if s.name == "sim"} - {-1})

    def _why(self, what) -> str:
        """`what`, and the drive trips so far: a trip the test did not make is the cause
        to look for (the live chain missing its deadlines)."""
        # (and the samples each chain node refused while the graph had not named their
        # publisher: a silence of the chain that no fault explains shows there)
        unconfirmed = {n: {k: v for k, v in self.probe.latest(n).items()
                           if k.startswith("unconfirmed") and v != "0"}
                       for n in ("sim", "derivator", "pendulum_controller", "joint_controller")}
        return f"{what}; drive trips at {self.drive_trips()} ns, faults made at " \
               f"{[f['t'] for f in self.faults.values()]} ns; unconfirmed {unconfirmed}"

    def back_to_idle(self, since: int) -> None:
        """The pendulum damped back to idle_down after the fault at `since`."""
        self._until(lambda: self.probe.mode == "idle_down" and
                    self.probe.modes[-1][0] > since, "idle_down after the fault")

    def unexpected_trips(self) -> list[int]:
        """The drive trips that no fault of the joint controller made (in its window)."""
        windows = [(f["t"] - REPORTED_WITHIN, f["t"] + FAULT_WINDOW)
                   for f in self.faults.values()] if self.node == "joint_controller" else []
        return [t for t in self.drive_trips() if not any(a <= t <= b for a, b in windows)]

    def _until(self, condition, what: str) -> None:
        """Spin until `condition`; at once an AssertionError if the drive trips for no
        fault of the test's (nothing releases it: the run would only wait out its time)."""
        try:
            self.spin_until(lambda: condition() or self.unexpected_trips(), what=what)
        except AssertionError as err:
            raise AssertionError(self._why(err)) from None
        assert not self.unexpected_trips(), self._why(f"the drive tripped waiting for {what}")

    def fault(self, sig: int) -> dict:
        pid = _child_pid(self.graph, self.node)
        # A fault of this process silences the chain only if no other node (one an
        # earlier run left on the domain) sends the same output.
        senders = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in
                   self.probe.get_publishers_info_by_topic(OUTPUTS[self.node])]
        assert senders == [f"/{self.node}"], f"{OUTPUTS[self.node]} sent by {senders}"
        # Both read before the signal, so both are before the true fault (the probe's
        # /clock trails the simulator; read after the wait below, it had caught up past
        # the fault by 60 ms once, one core busy); the node's last output, known after
        # the window, is a closer bound
        t = max(self.probe.now_ns, self._newest_effort())
        os.kill(pid, sig)
        if sig == signal.SIGSTOP:
            self.spin_until(lambda: process_state(pid) == "T", timeout=5.0,
                            what=f"{self.node} (pid {pid}) stopped by SIGSTOP")
        out = {"t": t, "pid": pid}
        if sig == signal.SIGSTOP and self.node == "joint_controller":
            until = time.monotonic() + STOP_TIME
            self.spin_until(lambda: time.monotonic() >= until, what="the frozen time")
            os.kill(pid, signal.SIGCONT)
        self.spin_until(lambda: self.probe.now_ns >= t + FAULT_WINDOW, timeout=60.0,
                        what="the fault window (the simulator runs on)")
        t = out["t"] = max(t, self._last_output(t))
        self.spin_until(lambda: self.probe.now_ns >= t + FAULT_WINDOW, timeout=60.0,
                        what="the rest of the fault window")
        if sig == signal.SIGSTOP and self.node != "joint_controller":
            os.kill(pid, signal.SIGCONT)
        # Judged up to the recovery: once the control chain is back (the joint controller
        # follows set-points again, those of a pendulum controller damping the fallen
        # pendulum), the arm moves on purpose (docs/faults.md).
        end = min(self._chain_back(t), t + FAULT_WINDOW)
        out["window_s"] = (end - t) / NS
        out["speed"], _ = self.probe.peaks(t, end)
        # (when each peak came, and the derivator's first output after the fault: a
        # failure then says whether the held arm was pulled, or kicked as the chain came
        # back)
        out["peak_after_s"] = (self.probe.peak_times(t, end) - t) / NS
        back = self.probe.joint_states_back(t)
        out["joint_states_back_s"] = None if back is None else (back - t) / NS
        out["displacement"] = self.probe.displacement(t, end)
        out["speed_whole_window"], _ = self.probe.peaks(t, t + FAULT_WINDOW)
        out["report"] = self._reported_at(t)
        print(f"{self.node} {signal.Signals(sig).name}: peak |q̇| {out['speed'].round(3)} "
              f"rad/s at {out['peak_after_s'].round(3)} s, moved "
              f"{out['displacement'].round(3)} rad over {out['window_s']:.2f} s "
              f"(peak over 4 s {out['speed_whole_window'].round(2)}), "
              f"reported {None if out['report'] is None else _latency_ms(out['report'])} "
              f"ms after the node's last input; joint states after the fault from "
              f"{out['joint_states_back_s']} s")
        self.faults[signal.Signals(sig).name] = out
        return out

    def _last_output(self, t: int) -> int:
        """Stamp of the node's last output before its silence (-1: not known): also a
        time before the fault, and closer to it than `t` when the probe, at normal
        priority, heard the graph late."""
        stamps = {"derivator": self.probe.joint_state_stamps,
                  "joint_controller": [s for s, _ in self.probe.efforts],
                  "pendulum_controller": [stamp_to_ns(m.header.stamp)
                                          for m in self.probe.states]}.get(self.node, [])
        stamps = sorted(s for s in set(stamps) if s >= t - REPORTED_WITHIN)
        for a, b in zip(stamps, stamps[1:]):
            if b - a > REPORTED_WITHIN:
                return a
        return -1

    def _chain_back(self, t: int) -> int:
        """Sim time at which the joint controller, stopped by the fault at `t`, follows
        set-points again (from its /diagnostics; far future if it has not)."""
        stopped = False
        for status in sorted(self.probe.statuses, key=lambda st: st.stamp_ns):
            if status.name != "joint_controller" or status.stamp_ns <= t:
                continue
            following = status.values.get("following") == "True"
            if stopped and following:
                return status.stamp_ns
            stopped = stopped or not following
        return 1 << 62

    def _newest_effort(self) -> int:
        return max((t for t, _ in self.probe.efforts), default=-1)

    def _reported_at(self, t: int) -> tuple[int, int] | None:
        """(sim time of the fault's report on /diagnostics, the newest input the reporting
        node had then), both from that node's own record (None: no report). The drive
        reports its own newest effort command; the joint controller, stopping the arm for
        a stale input, the newest joint state or set-point it had."""
        if self.node == "joint_controller":
            at, last = "drive_fault_at_ns", "drive_last_command_ns"
            errors = self.probe.errors_of("sim")
        else:
            at = "stopped_since_ns"
            last = "last_joint_state_ns" if self.node == "derivator" else "last_setpoint_ns"
            errors = self.probe.errors_of("joint_controller")
        reports = sorted((int(s.values[at]), int(s.values.get(last, -1))) for s in errors
                         if int(s.values.get(at, -1)) > t - REPORTED_WITHIN)
        return reports[0] if reports else None

    def swing_up_succeeds(self) -> dict:
        client = self.swing("swing_up")
        self.spin_until(lambda: client.done, timeout=60.0, what="the swing-up")
        return client.summary()


@pytest.fixture(scope="module", params=list(EXECUTABLES))
def scenario(request, tmp_path_factory):
    node = request.param
    env = dict(os.environ)
    graph = subprocess.Popen([str(GRAPH), "--mode", "realtime", "--respawn"], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    s = Scenario(context, graph, node)
    # The graph's output (its nodes' logs too) is drained all along: a full pipe would
    # block the nodes.
    lines: list[str] = []
    ready = threading.Event()

    def drain():
        for line in graph.stdout:
            lines.append(line)
            if "twokpi-graph: ready" in line:
                ready.set()
        ready.set()
    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        assert ready.wait(120.0) and graph.poll() is None, "".join(lines[-30:])
        s.swing_up()
        s.stop_fault = s.fault_after(signal.SIGSTOP)
        s.kill_fault = s.fault_after(signal.SIGKILL)
        s.graph_alive = graph.poll() is None
    finally:
        graph.send_signal(signal.SIGINT)
        s.graph_code = graph.wait(timeout=60)
        reader.join(timeout=10)
        s.graph_output = "".join(lines)
        log = tmp_path_factory.mktemp("graph") / f"{node}.log"
        log.write_text(s.graph_output)
        print(f"{node}: /reset asked {s.resets}; drive trips at {s.drive_trips()} ns; "
              f"load average {os.getloadavg()}; graph log {log}")
    yield s
    context.try_shutdown()


def _fault_after(self, sig) -> dict:
    """The fault `sig` during a hold upright, then the recovery this node's case asks
    for; the pendulum is upright again after a SIGSTOP."""
    self.hold_upright()
    out = self.fault(sig)
    if sig == signal.SIGKILL:
        self.spin_until(lambda: _child_pid(self.graph, self.node) != out["pid"],
                        timeout=30.0, what="the respawn")
        out["respawned"] = True
        if self.node == "derivator":
            self.back_to_idle(out["t"])
            out["swing_up"] = self.swing_up()
        return out
    if self.node == "planner":  # the loop never noticed: the hold goes on
        self.spin_until(lambda: self.hold.done, what="the hold's end")
        out["hold"] = self.hold.summary()
        return out
    if self.node == "joint_controller":
        out["braked_until_reset"] = bool(self.probe.latest("sim").get("drive_fault"))  # its reason
        out["reset"] = self.reset()
        print(f"joint_controller: /reset after the freeze: {out['reset'].message}")
    self.back_to_idle(out["t"])
    out["swing_up"] = self.swing_up()
    return out


Scenario.fault_after = _fault_after


def test_the_arm_stays_held_within_the_limits_after_every_fault(scenario):
    for name, out in scenario.faults.items():
        assert out["speed"].max() < HELD_SPEED, (scenario.node, name, out)
        assert out["displacement"].max() < MAX_DISPLACEMENT, (scenario.node, name, out)
        # the recovery's damping, if it began in the window, within the joints' limits
        assert (out["speed_whole_window"] < MODEL.velocity_limit).all(), (scenario.node, out)


def test_the_fault_is_reported_within_50_ms(scenario):
    for name, out in scenario.faults.items():
        if scenario.node == "planner":
            assert out["report"] is None, out  # nothing was wrong with the control loop
        else:
            assert out["report"] is not None, (name, out)
            at, last_input = out["report"]
            # Judged from the reporting node's own record: from the newest input it had
            # (the probe, at normal priority, may not have heard the last ones).
            assert last_input >= out["t"] - REPORTED_WITHIN, (name, out)  # this fault's
            assert at - last_input <= REPORTED_WITHIN, (name, out)


def test_the_simulator_runs_on_and_the_graph_outlives_the_dead_node(scenario):
    assert scenario.graph_alive
    assert f"NODE DIED: {scenario.node}" in scenario.graph_output
    assert "killed by signal SIGKILL" in scenario.graph_output
    assert f"respawned {scenario.node}" in scenario.graph_output
    assert scenario.kill_fault["respawned"]


def test_recovery_after_the_freeze_and_a_new_swing_up(scenario):
    out = scenario.stop_fault
    if scenario.node == "planner":
        assert out["hold"]["success"], out["hold"].get("message")  # the loop never noticed
        return
    if scenario.node == "joint_controller":
        assert out["braked_until_reset"], "the drive released itself"
        assert out["reset"].success, out["reset"].message
    assert out["swing_up"]["success"], out["swing_up"].get("message")


@pytest.mark.parametrize("scenario", ["derivator"], indirect=True)  # the others: no recovery
def test_respawned_derivator_the_pendulum_is_damped_and_a_swing_up_succeeds(scenario):
    out = scenario.kill_fault
    assert out["swing_up"]["success"], out["swing_up"].get("message")


def test_the_drive_tripped_only_for_the_faults_of_the_joint_controller(scenario):
    """No trip but one per fault of the joint controller (its freeze, its death), in that
    fault's window; the one /reset asked for, after the freeze, released the drive."""
    assert scenario.unexpected_trips() == [], scenario._why("")
    if scenario.node != "joint_controller":
        assert scenario.drive_trips() == [] and scenario.resets == [], scenario._why("")
        return
    trips = scenario.drive_trips()
    assert [sum(f["t"] - REPORTED_WITHIN <= t <= f["t"] + FAULT_WINDOW for t in trips)
            for f in scenario.faults.values()] == [1, 1], scenario._why("")
    assert len(scenario.resets) == 1 and scenario.stop_fault["reset"].success
