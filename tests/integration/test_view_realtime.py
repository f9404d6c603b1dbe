"""Watching never harms the robot: Foxglove clients come and go on a realtime graph.

The graph runs in realtime mode with the view (`twokpi-graph --mode realtime --view`),
its control chain at SCHED_FIFO as CI runs it. Once it is up, a Foxglove client
connects, subscribes to every channel, watches, unsubscribes and leaves, CYCLES times
in a row; one of the clients drops its connection without a closing handshake and one
sends garbage first. Judged from the simulator's own record (its /diagnostics): the
drive never faulted, from the start to after a swing-up that follows the clients and
succeeds at its first try. What the clients cost in missed control instants is a
figure, printed here and measured against quiet holds by bench/bench_view.py.
"""

from __future__ import annotations

import json
import socket

import pytest
import rclpy
from capabilities import fifo_refused
from faultrun import Run
from foxclient import FoxClient
from twokpi_bringup.graph import Graph

pytestmark = [
    pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime,
    pytest.mark.skipif(bool(fifo_refused()), reason=f"the realtime graph's chain needs "
                       f"SCHED_FIFO: {fifo_refused()}"),
]

CYCLES = 20
#: Wall seconds a client watches every channel.
WATCH = 0.5


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _watch_once(url: str, how: str) -> int:
    """One client's visit; how many messages it got."""
    with FoxClient(url) as client:
        assert client.pump(lambda r: {"/joint_states", "/tf", "/pendulum_state"} <= set(r.channels))
        if how == "garbage":
            client.ws.send(b"\xff\x00garbage")
            client.ws.send("{not json")
        client.subscribe(*sorted(client.received.channels))
        assert client.pump(lambda r: "/joint_states" in r.messages, timeout=30)
        client.pump(lambda r: False, timeout=WATCH)
        got = sum(len(m) for m in client.received.messages.values())
        if how == "abrupt":
            client.abort()
        else:
            client.send_json({"op": "unsubscribe",
                              "subscriptionIds": list(client._topics_by_sub)})
    return got


def _missed(run: Run) -> int:
    return int(json.loads(run.diagnostics("sim")["timing"])["missed_control_instants"])


def test_clients_coming_and_going_never_trip_the_drive(tmp_path):
    port = _free_port()
    graph = Graph(mode="realtime", view_port=port, log_dir=tmp_path / "logs", fifo=10)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    graph.start()
    try:
        graph.wait_ready(context, timeout=90.0)
        run = Run(context, graph)
        before = _missed(run)
        got = [_watch_once(f"ws://127.0.0.1:{port}",
                           "abrupt" if i == 7 else "garbage" if i == 13 else "clean")
               for i in range(CYCLES)]
        run.probe.statuses.clear()  # what the simulator says from now on
        missed = _missed(run) - before
        swing = run.swing("swing_up")
        run.spin_until(lambda: swing.done, what="the swing-up after the clients")
        sim = run.diagnostics("sim")
    finally:
        graph.stop()
    context.try_shutdown()
    print(f"{CYCLES} clients got {min(got)} to {max(got)} messages each; the simulator "
          f"missed {missed} control instants meanwhile (chain at SCHED_FIFO 10)")
    assert min(got) > 0
    assert sim["drive_fault"] == "" and sim["drive_fault_at_ns"] == "-1", sim
    out = swing.summary()
    assert out["success"], out
