"""The whole graph in one process, one executor, over real DDS: swing_up to upright."""

from __future__ import annotations

import time

import pytest
from twokpi.nodes.swing_client import SwingClient
from twokpi_bringup.inprocess import build_graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_swing_up_in_one_process_reaches_and_holds_upright(ros_context):
    graph = build_graph(ros_context)
    client = SwingClient(context=ros_context, settle_time=1.5)
    graph.executor.add_node(client)
    try:
        spin = graph.executor.spin_once
        deadline = time.monotonic() + 300.0
        while not client.client.service_is_ready():
            spin(timeout_sec=0.1)
        assert client.wait_listening(spin, 60.0)
        client.request("swing_up", start_delay=0.3)
        while not client.done and time.monotonic() < deadline:
            spin(timeout_sec=0.1)
        out = client.summary()
        sim = graph.nodes["sim"]
        assert sim.lockstep_timeouts == 0
        assert sim.guard.rejected_total == 0
    finally:
        graph.executor.remove_node(client)
        client.destroy_node()
        graph.close()
    print(out)
    assert out["success"], out
    assert out["max_angle_from_up_in_hold_deg"] < 2.0
    assert out["final_angle_from_up_deg"] < 2.0
    # 12.1 mm measured (lockstep in one process: deterministic); 20 mm leaves the margin
    # of test_faults_processes' SWING_UP_ERROR, where 50 mm passed four times worse
    assert out["max_position_error"]["swing_up"] < 0.02
