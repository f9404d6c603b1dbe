"""Running one manoeuvre on the multi-process graph and measuring it from outside.

`run_on_graph` starts the graph (twokpi_bringup.graph.Graph: one process per node),
waits until it is connected, asks /plan for the manoeuvre through the same
SwingClient as twokpi-swing and the demo, follows it to its outcome, and stops the
graph. What it measures, without adding any subscription to the graph's control
topics beyond the SwingClient's own:
- wall time at which each /joint_efforts command reaches the bench process, with its
  stamp (sim time): the sim-time rate and the control period achieved;
- every node's /diagnostics (1 Hz), the simulator's "timing" JSON above all;
- CPU seconds of every node process (/proc/<pid>/stat) over the manoeuvre, and of each
  of their threads (/proc/<pid>/task: which thread burns it, e.g. under SCHED_FIFO).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from benchlib import (
    cpu_share,
    cpu_snapshot,
    machine_cpu,
    machine_load,
    ros_environment,
    thread_cpu_share,
    thread_cpu_snapshot,
)

#: Plan requests before giving up on a graph that refuses them, and the wall seconds
#: to wait before each for every node to report OK.
REQUEST_ATTEMPTS = 5
HEALTHY_WAIT = 10.0
GRAPH_NODES = ("sim", "derivator", "pendulum_controller", "joint_controller", "planner")


@dataclass
class GraphRun:
    outcome: dict
    startup_s: float
    wall_s: float                        # from the /plan answer to the outcome
    start_ns: int
    end_ns: int
    effort_wall: np.ndarray              # wall s (monotonic) at reception
    effort_stamp_ns: np.ndarray
    diagnostics: dict                    # node -> last values (dict)
    sim_history: list = field(default_factory=list)  # (wall, values) of the simulator
    cpu: dict = field(default_factory=dict)          # process -> share of one core
    threads: dict = field(default_factory=dict)      # process -> {thread name: share}
    cpu_bench: float = 0.0
    exit_codes: dict = field(default_factory=dict)
    states: list = field(default_factory=list)       # PendulumState messages (keep_states)
    efforts: list = field(default_factory=list)      # JointState efforts (keep_states)
    truth: list = field(default_factory=list)        # ground-truth JointState (ground_truth)
    machine: dict = field(default_factory=dict)      # cores busy, other work (benchlib)

    def sim_rate(self, t0_ns: int | None = None, t1_ns: int | None = None) -> float:
        """Simulated seconds per wall second between two sim times (default: the run)."""
        t0_ns = self.start_ns if t0_ns is None else t0_ns
        t1_ns = self.end_ns if t1_ns is None else t1_ns
        sel = (self.effort_stamp_ns >= t0_ns) & (self.effort_stamp_ns <= t1_ns)
        if sel.sum() < 2:
            return float("nan")
        stamps, wall = self.effort_stamp_ns[sel], self.effort_wall[sel]
        return float((stamps[-1] - stamps[0]) / 1e9 / (wall[-1] - wall[0]))

    def cpu_per_sim_second(self) -> float:
        """CPU seconds of the graph's processes per simulated second over the run (their
        cores divided by the simulated seconds per wall second)."""
        return sum(self.cpu.values()) / self.sim_rate()

    def sim_timing(self) -> dict:
        raw = self.diagnostics.get("sim", {}).get("timing")
        return json.loads(raw) if raw else {}


def run_on_graph(mode: str, maneuver: str, hold_time: float, settle: float, *,
                 timeout: float = 90.0, log_dir: Path | None = None, overrides=None,
                 on_progress=None, keep_states: bool = False,
                 ground_truth: bool = False, start_delay: float = 0.0,
                 fifo_priority: int = 0, groups=None, hosts=None) -> GraphRun:
    """Start the graph, run `maneuver`, measure it, stop the graph (always).

    keep_states: keep every /pendulum_state and /joint_efforts message (run.states,
    run.efforts); ground_truth: also subscribe to /ground_truth/joint_states (run.truth:
    one more subscriber at the measurement rate, so not for speed measurements);
    start_delay: sim seconds between the /plan answer and the start (0: the planner's);
    fifo_priority: the graph's --fifo (the control chain under SCHED_FIFO at this
    priority once built; needs CAP_SYS_NICE; the kernel's RT throttling keeps 5 % for
    the rest);
    groups: the graph's process groups (None: the YAML's, () a process per node);
    hosts: split the graph over these hosts (twokpi_bringup.hosts; the caller runs on
    the control host).
    """
    ros_environment()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from twokpi.nodes.convert import stamp_to_ns
    from twokpi.nodes.qos import STREAM
    from twokpi.nodes.swing_client import SwingClient
    from twokpi_bringup.graph import Graph

    class TimedSwingClient(SwingClient):
        """The SwingClient, also noting when each effort command arrives (wall), and
        every /diagnostics."""

        def __init__(self, *a, **kw):
            self.effort_log: list[tuple[float, int]] = []
            self.efforts: list = [] if keep_states else _Discard()
            self.states: list = []
            super().__init__(*a, **kw)

        def _on_effort(self, msg, *rest):
            self.effort_log.append((time.monotonic(), stamp_to_ns(msg.header.stamp)))
            self.efforts.append(msg)
            super()._on_effort(msg, *rest)

        def _on_state(self, msg, *rest):
            if keep_states:
                self.states.append(msg)
            super()._on_state(msg, *rest)

        def _on_diagnostics(self, msg, *rest):
            on_diagnostics(msg)
            super()._on_diagnostics(msg, *rest)

    diagnostics: dict[str, dict] = {}
    sim_history: list = []
    refusals: list[str] = []

    levels: dict[str, object] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            diagnostics[status.name] = values
            levels[status.name] = status.level
            if status.name == "sim":
                sim_history.append((time.monotonic(), values))

    graph = Graph(mode=mode, log_dir=log_dir, overrides=overrides or {}, groups=groups,
                  hosts=hosts, fifo=fifo_priority)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    client = None
    try:
        started = time.monotonic()
        graph.start()
        graph.wait_ready(context, timeout=timeout)
        startup = time.monotonic() - started
        client = TimedSwingClient(context=context, settle_time=settle, progress=on_progress)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(client)
        truth: list = []
        if ground_truth:
            from sensor_msgs.msg import JointState

            client.create_subscription(JointState, "/ground_truth/joint_states",
                                       truth.append, STREAM)
        if not client.client.wait_for_service(timeout_sec=30.0):
            raise RuntimeError("no /plan service")
        # The probe hears every stream before the request, so that it sees the
        # manoeuvre from its first sample (DDS matching trails the graph view).
        if not client.wait_listening(executor.spin_once, 20.0):
            raise RuntimeError("no /pendulum_state or /joint_efforts from the graph")
        until = time.monotonic() + 20.0
        while ground_truth and not truth and time.monotonic() < until:
            executor.spin_once(timeout_sec=0.05)
        healthy_wait = time.monotonic()
        for attempt in range(REQUEST_ATTEMPTS):
            # A graph still settling after its start (a node reporting WARN or ERROR)
            # may refuse the plan: wait for every node to be OK, and ask again.
            until = time.monotonic() + HEALTHY_WAIT
            while time.monotonic() < until and not all(
                    levels.get(n) == DiagnosticStatus.OK for n in GRAPH_NODES):
                executor.spin_once(timeout_sec=0.1)
            client.request(maneuver, 0.0, hold_time, start_delay)
            while client.response is None:
                executor.spin_once(timeout_sec=0.1)
                if graph.dead():
                    raise RuntimeError(f"a node died: {graph.dead()}")
            if client.response.success or attempt == REQUEST_ATTEMPTS - 1:
                break
            refusals.append(client.response.message)
            client.response, client.future, client.done = None, None, False
            time.sleep(1.0)
        if not client.response.success:
            raise RuntimeError(f"/plan refused {maneuver}: {client.response.message}")
        t_answer = time.monotonic()
        healthy_wait = t_answer - healthy_wait
        cpu0, bench0, mach0 = cpu_snapshot(graph.procs), time.process_time(), machine_cpu()
        threads0 = thread_cpu_snapshot(graph.procs)
        deadline = t_answer + 10.0 * (client.response.duration + settle) + 60.0
        while not client.done:
            executor.spin_once(timeout_sec=0.1)
            if graph.dead():
                raise RuntimeError(f"a node died: {graph.dead()}")
            if time.monotonic() > deadline:
                raise RuntimeError("the manoeuvre did not end in time")
        wall = time.monotonic() - t_answer
        cpu1, bench1, mach1 = cpu_snapshot(graph.procs), time.process_time(), machine_cpu()
        threads1 = thread_cpu_snapshot(graph.procs)
        # one more round of diagnostics, for the simulator's figures at the end
        until = time.monotonic() + 1.2
        n_seen = len(sim_history)
        while time.monotonic() < until and len(sim_history) == n_seen:
            executor.spin_once(timeout_sec=0.1)
        outcome = {**client.summary(), "refusals_before_start": refusals,
                   "wall_s_from_ready_to_answer": healthy_wait,
                   "node_levels_at_request": {
                       n: int.from_bytes(bytes(levels.get(n, b"\xff")), "big")
                       for n in GRAPH_NODES}}
        log = np.array(client.effort_log, dtype=float).reshape(-1, 2)
        run = GraphRun(outcome=outcome, startup_s=startup, wall_s=wall,
                       start_ns=client.start_ns, end_ns=client.end_ns,
                       effort_wall=log[:, 0], effort_stamp_ns=log[:, 1].astype(np.int64),
                       diagnostics=dict(diagnostics), sim_history=sim_history,
                       cpu=cpu_share(cpu0, cpu1, wall), cpu_bench=(bench1 - bench0) / wall,
                       states=client.states, efforts=list(client.efforts), truth=truth,
                       threads=thread_cpu_share(threads0, threads1, wall))
        run.machine = machine_load(mach0, mach1, wall,
                                   sum(run.cpu.values()) + run.cpu_bench)
    finally:
        if client is not None:
            executor.remove_node(client)
            executor.shutdown()  # before the context: its guard conditions belong to it
            client.destroy_node()
        codes = graph.stop()
        context.try_shutdown()
    run.exit_codes = codes
    return run


class _Discard(list):
    def append(self, _):
        pass


def period_stats(wall_times, nominal: float) -> dict:
    """Mean period, and p99 / max of |period − nominal| (s), of successive events."""
    d = np.diff(np.asarray(wall_times, float))
    if d.size == 0:
        return {"n": 0}
    jitter = np.abs(d - nominal)
    return {"n": int(d.size), "mean": float(d.mean()),
            "p99_jitter": float(np.percentile(jitter, 99)),
            "max_jitter": float(jitter.max())}
