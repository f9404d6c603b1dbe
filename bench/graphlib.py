"""Running one manoeuvre on the multi-process graph and measuring it from outside.

`run_on_graph` starts the graph (twokpi_bringup.graph.Graph: one process per node),
waits until it is connected, asks /plan for the manoeuvre through the same
SwingClient as twokpi-swing and the demo, follows it to its outcome, and stops the
graph. What it measures, without adding any subscription to the graph's control
topics beyond the SwingClient's own:
- wall time at which each /joint_efforts command reaches the bench process, with its
  stamp (sim time): the sim-time rate and the control period achieved;
- every node's /diagnostics (1 Hz), the simulator's "timing" JSON above all;
- CPU seconds of every node process (/proc/<pid>/stat) over the manoeuvre.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from benchlib import cpu_share, cpu_snapshot, ros_environment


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
    cpu: dict = field(default_factory=dict)          # node -> share of one core
    cpu_bench: float = 0.0
    exit_codes: dict = field(default_factory=dict)

    def sim_rate(self, t0_ns: int | None = None, t1_ns: int | None = None) -> float:
        """Simulated seconds per wall second between two sim times (default: the run)."""
        t0_ns = self.start_ns if t0_ns is None else t0_ns
        t1_ns = self.end_ns if t1_ns is None else t1_ns
        sel = (self.effort_stamp_ns >= t0_ns) & (self.effort_stamp_ns <= t1_ns)
        if sel.sum() < 2:
            return float("nan")
        stamps, wall = self.effort_stamp_ns[sel], self.effort_wall[sel]
        return float((stamps[-1] - stamps[0]) / 1e9 / (wall[-1] - wall[0]))

    def sim_timing(self) -> dict:
        raw = self.diagnostics.get("sim", {}).get("timing")
        return json.loads(raw) if raw else {}


def run_on_graph(mode: str, maneuver: str, hold_time: float, settle: float, *,
                 timeout: float = 90.0, log_dir: Path | None = None, overrides=None,
                 on_progress=None) -> GraphRun:
    """Start the graph, run `maneuver`, measure it, stop the graph (always)."""
    ros_environment()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from twokpi.nodes.qos import STREAM
    from twokpi.nodes.swing_client import SwingClient
    from twokpi.nodes.convert import stamp_to_ns
    from twokpi_bringup.graph import Graph

    class TimedSwingClient(SwingClient):
        """The SwingClient, also noting when each effort command arrives (wall)."""

        def __init__(self, *a, **kw):
            self.effort_log: list[tuple[float, int]] = []
            super().__init__(*a, **kw)

        def _on_effort(self, msg):
            self.effort_log.append((time.monotonic(), stamp_to_ns(msg.header.stamp)))
            super()._on_effort(msg)

    diagnostics: dict[str, dict] = {}
    sim_history: list = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            diagnostics[status.name] = values
            if status.name == "sim":
                sim_history.append((time.monotonic(), values))

    graph = Graph(mode=mode, log_dir=log_dir, overrides=overrides or {})
    context = rclpy.context.Context()
    rclpy.init(context=context)
    client = None
    try:
        started = time.monotonic()
        graph.start()
        graph.wait_ready(context, timeout=timeout)
        startup = time.monotonic() - started
        client = TimedSwingClient(context=context, settle_time=settle, progress=on_progress)
        client.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, STREAM)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(client)
        if not client.client.wait_for_service(timeout_sec=30.0):
            raise RuntimeError("no /plan service")
        client.request(maneuver, 0.0, hold_time, 0.0)
        while client.response is None:
            executor.spin_once(timeout_sec=0.1)
            if graph.dead():
                raise RuntimeError(f"a node died: {graph.dead()}")
        t_answer = time.monotonic()
        cpu0, bench0 = cpu_snapshot(graph.procs), time.process_time()
        deadline = t_answer + 10.0 * (client.response.duration + settle) + 60.0
        while not client.done:
            executor.spin_once(timeout_sec=0.1)
            if graph.dead():
                raise RuntimeError(f"a node died: {graph.dead()}")
            if time.monotonic() > deadline:
                raise RuntimeError("the manoeuvre did not end in time")
        wall = time.monotonic() - t_answer
        cpu1, bench1 = cpu_snapshot(graph.procs), time.process_time()
        # one more round of diagnostics, for the simulator's figures at the end
        until = time.monotonic() + 1.2
        n_seen = len(sim_history)
        while time.monotonic() < until and len(sim_history) == n_seen:
            executor.spin_once(timeout_sec=0.1)
        outcome = client.summary()
        log = np.array(client.effort_log, dtype=float).reshape(-1, 2)
        run = GraphRun(outcome=outcome, startup_s=startup, wall_s=wall,
                       start_ns=client.start_ns, end_ns=client.end_ns,
                       effort_wall=log[:, 0], effort_stamp_ns=log[:, 1].astype(np.int64),
                       diagnostics=dict(diagnostics), sim_history=sim_history,
                       cpu=cpu_share(cpu0, cpu1, wall), cpu_bench=(bench1 - bench0) / wall)
        executor.remove_node(client)
    finally:
        if client is not None:
            client.destroy_node()
        codes = graph.stop()
        context.try_shutdown()
    run.exit_codes = codes
    return run


def period_stats(wall_times, nominal: float) -> dict:
    """Mean period, and p99 / max of |period − nominal| (s), of successive events."""
    d = np.diff(np.asarray(wall_times, float))
    if d.size == 0:
        return {"n": 0}
    jitter = np.abs(d - nominal)
    return {"n": int(d.size), "mean": float(d.mean()), "p99_jitter": float(np.percentile(jitter, 99)),
            "max_jitter": float(jitter.max())}
