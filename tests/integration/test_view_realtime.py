"""Watching never harms the robot: Foxglove clients come and go on a realtime graph.

The graph runs in realtime mode with the view (`twokpi-graph --mode realtime --view`),
its control chain at the priority the machine allows (SCHED_FIFO where it can, as CI
runs). Once it is up, a Foxglove client connects, subscribes to every channel, watches,
unsubscribes and leaves, 20 times in a row; one of the clients drops its connection
without a closing handshake and one sends garbage first. Judged from the simulator's own
stamped record (its /diagnostics), not from what the probe hears:
- the drive never faulted;
- the control instants missed while clients came and went are no more than the graph
  missed in a quiet hold of the same length before them, plus a margin of
  QUIET_MARGIN instants (a missed instant is a late command, not a fault: the drive
  brakes only after 36 ms without one);
- a swing-up after it succeeds at its first try.
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time

import pytest
import rclpy
from foxclient import FoxClient
from twokpi_bringup.graph import Graph, chain_priority

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STARTUP = 120.0
CYCLES = 20
#: Wall seconds a client watches, and of the quiet hold measured before the clients.
WATCH = 0.5
#: Missed instants allowed beyond the quiet rate: a few late commands while the
#: subscriptions appear (20 cycles, 40 subscription changes per topic).
QUIET_MARGIN = 10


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
        self._node = Node("view_test_probe", context=context)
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
            assert self._cond.wait_for(lambda: self.updates > seen, timeout), "no /diagnostics"
            return dict(self.values)

    def missed(self) -> int:
        return int(json.loads(self.fresh()["timing"])["missed_control_instants"])

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self._node.destroy_node()


def _watch_once(url: str, how: str) -> None:
    with FoxClient(url, timeout=STARTUP) as client:
        assert client.pump(lambda r: {"/joint_states", "/tf", "/pendulum_state"} <= set(r.channels))
        if how == "garbage":
            client.ws.send(b"\xff\x00garbage")
            client.ws.send("{not json")
        topics = sorted(client.received.channels)
        client.subscribe(*topics)
        assert client.pump(lambda r: "/joint_states" in r.messages, timeout=30)
        client.pump(lambda r: False, timeout=WATCH)
        if how == "abrupt":
            client.abort()
            return
        subscriptions = list(client._topics_by_sub)
        client.send_json({"op": "unsubscribe", "subscriptionIds": subscriptions})


def test_clients_coming_and_going_never_trip_the_drive(tmp_path):
    from twokpi.cli.swing import run_swing

    port = _free_port()
    graph = Graph(mode="realtime", view_port=port, log_dir=tmp_path / "logs",
                  fifo=chain_priority(None, "realtime"))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    record = None
    try:
        graph.start()
        graph.wait_ready(context, timeout=STARTUP)
        record = SimRecord(context)
        quiet_start, start = record.missed(), time.monotonic()
        time.sleep(CYCLES * (WATCH + 0.3))  # a quiet hold as long as the watching below
        quiet = record.missed() - quiet_start
        quiet_s = time.monotonic() - start
        watched_start, start = record.missed(), time.monotonic()
        url = f"ws://127.0.0.1:{port}"
        for i in range(CYCLES):
            _watch_once(url, "abrupt" if i == 7 else "garbage" if i == 13 else "clean")
        after = record.fresh()
        watched = int(json.loads(after["timing"])["missed_control_instants"]) - watched_start
        watched_s = time.monotonic() - start
        assert after["drive_fault"] == "" and after["drive_fault_at_ns"] == "-1", after
        print(f"missed: {quiet} in {quiet_s:.1f} s quiet, {watched} in {watched_s:.1f} s "
              f"with {CYCLES} clients (chain priority {graph.fifo})")
        assert watched <= quiet * watched_s / quiet_s + QUIET_MARGIN, (quiet, watched)
        args = argparse.Namespace(maneuver="swing_up", radius=0.0, hold_time=1.0,
                                  start_delay=0.0, settle=1.0, wait=30.0, json=True)
        outcome = run_swing(args, context)
        assert outcome["success"], outcome
    finally:
        if record is not None:
            record.close()
        graph.stop()
        context.try_shutdown()
