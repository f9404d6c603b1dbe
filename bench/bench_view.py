"""What watching costs a realtime graph: missed control instants with and without a view.

Three graphs in realtime mode, one after the other, the control chain at the priority
the machine allows (SCHED_FIFO where it can): without the live view; with the view and
no client; with the view and a Foxglove client that connects, subscribes to every
channel, watches WATCH seconds, unsubscribes and leaves, CYCLES times in a row (one of
them drops the connection, one sends garbage first). For each: the control instants the
simulator counted as missed in a quiet hold of HOLD seconds right after start-up and in
the phase after it (the clients' phase, or as long a quiet one), and whether the drive
faulted. Read from the simulator's own /diagnostics. Prints the figures; judges nothing.
"""

from __future__ import annotations

import json
import socket
import sys
import threading
import time
from pathlib import Path

import benchlib

NAME = "view"
WATCH = 0.5


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SimRecord:
    """The simulator's newest /diagnostics values, from a thread of its own."""

    def __init__(self, context):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from twokpi.nodes.qos import STREAM

        self.values: dict[str, str] = {}
        self.updates = 0
        self._cond = threading.Condition()
        self._node = Node("bench_view_probe", context=context)
        self._node.create_subscription(DiagnosticArray, "/diagnostics", self._on, STREAM)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.1)

    def _on(self, msg):
        for status in msg.status:
            if status.name == "sim":
                with self._cond:
                    self.values = {kv.key: kv.value for kv in status.values}
                    self.updates += 1
                    self._cond.notify_all()

    def fresh(self, timeout: float = 10.0) -> dict[str, str]:
        """The first values published after this call (the simulator reports once a second)."""
        with self._cond:
            seen = self.updates
            if not self._cond.wait_for(lambda: self.updates > seen, timeout):
                raise RuntimeError("no /diagnostics from the simulator")
            return dict(self.values)

    def missed(self) -> int:
        return int(json.loads(self.fresh()["timing"])["missed_control_instants"])

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self._node.destroy_node()


def _watch_once(url: str, how: str) -> None:
    sys.path.insert(0, str(benchlib.BENCH_DIR.parent / "tests" / "support"))
    from foxclient import FoxClient

    with FoxClient(url, timeout=60) as client:
        if not client.pump(lambda r: {"/joint_states", "/tf"} <= set(r.channels)):
            raise RuntimeError("the view advertised no /joint_states")
        if how == "garbage":
            client.ws.send(b"\xff\x00garbage")
            client.ws.send("{not json")
        client.subscribe(*sorted(client.received.channels))
        client.pump(lambda r: False, timeout=WATCH)
        if how == "abrupt":
            client.abort()
            return
        client.send_json({"op": "unsubscribe", "subscriptionIds": list(client._topics_by_sub)})


def run(case: str, hold: float, cycles: int, log_dir: Path) -> dict:
    import rclpy
    from twokpi_bringup.graph import Graph, chain_priority

    port = _free_port()
    graph = Graph(mode="realtime", view_port=None if case == "no view" else port,
                  log_dir=log_dir, fifo=chain_priority(None, "realtime"))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    record = None
    try:
        graph.start()
        graph.wait_ready(context, timeout=120)
        record = SimRecord(context)
        first, start = record.missed(), time.monotonic()
        time.sleep(hold)
        second = record.missed()
        quiet_s, start = time.monotonic() - start, time.monotonic()
        if case == "view and clients":
            for i in range(cycles):
                _watch_once(f"ws://127.0.0.1:{port}",
                            "abrupt" if i == 7 else "garbage" if i == 13 else "clean")
        else:
            time.sleep(cycles * (WATCH + 0.3))
        end = record.fresh()
        return {"chain_priority": graph.fifo, "after_start_s": quiet_s,
                "missed_after_start": second - first, "phase_s": time.monotonic() - start,
                "missed_in_phase": int(json.loads(end["timing"])["missed_control_instants"])
                - second, "drive_fault": end["drive_fault"]}
    finally:
        if record is not None:
            record.close()
        graph.stop()
        context.try_shutdown()


def main(argv=None) -> int:
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--hold", type=float, default=16.0,
                   help="s of quiet hold right after start-up (default 16)")
    p.add_argument("--cycles", type=int, default=20, help="clients, one after the other")
    args = p.parse_args(argv)
    benchlib.ros_environment()
    hold, cycles = (2.0, 2) if args.smoke else (args.hold, args.cycles)
    logs = Path(args.results_dir) / "view-logs"
    results = {case: run(case, hold, cycles, logs / case.replace(" ", "_"))
               for case in ("no view", "view, no client", "view and clients")}
    path = benchlib.write_results(NAME, args, results)
    print(f"realtime graph, chain priority {results['no view']['chain_priority']}: missed "
          f"control instants in {hold:g} s after start-up, then in a phase of {cycles} "
          "clients (or as long a quiet one)")
    print(benchlib.table(("graph", "after start", "in the phase", "phase s", "drive fault"),
                         [(case, r["missed_after_start"], r["missed_in_phase"],
                           r["phase_s"], r["drive_fault"] or "none")
                          for case, r in results.items()]))
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
