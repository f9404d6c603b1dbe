"""The whole graph in one process, one executor, over real DDS: swing_up to upright,
through twokpi's pytest plugin (twokpi/testing.py), as a user's test would."""

from __future__ import annotations

import os

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_swing_up_in_one_process_reaches_and_holds_upright(twokpi_graph):
    graph = twokpi_graph()
    # a domain of its own, not the test run's
    assert graph.context.get_domain_id() != int(os.environ["ROS_DOMAIN_ID"])
    out = graph.swing("swing_up", settle_time=1.5, start_delay=0.3)
    sim = graph.nodes["sim"]
    assert sim.lockstep_timeouts == 0
    assert sim.guard.rejected_total == 0
    print(out)
    assert out["success"], out
    assert out["max_angle_from_up_in_hold_deg"] < 2.0
    assert out["final_angle_from_up_deg"] < 2.0
    # 12.1 mm measured (lockstep in one process: deterministic); 20 mm leaves the margin
    # of test_faults_processes' SWING_UP_ERROR, where 50 mm passed four times worse
    assert out["max_position_error"]["swing_up"] < 0.02
