"""The joint controller's pairing, deadlines and stop decision (core/control_instants.py)."""

from __future__ import annotations

import numpy as np
import pytest
from twokpi.core.control_instants import ERROR, WARN, ControlInstants
from twokpi.core.safety import CountFallback, SafeStop

MS = 1_000_000
PERIOD = 12 * MS
STALE = 50 * MS
RES = [0.000314] * 3 + [0.000628, 0.000785]
COUNTS = [100, 2000, -3000, 0, 0]


def _instants(realtime: bool, answer_timeout: float = 2.0) -> ControlInstants:
    stop = SafeStop(40.0, [-3.0] * 3, [3.0] * 3)
    return ControlInstants(PERIOD, STALE, stop, CountFallback(RES, PERIOD),
                           realtime=realtime, answer_timeout=answer_timeout)


def _state(v=0.1):
    return np.array([0.1, 0.6, -1.9, 0.0, 0.0]), np.array([v, v, v, 0.0, 0.0])


def _sp(v=0.2):
    return np.full(3, v)


def _follow(c, t, wall=0.0, v=0.2):
    """A whole instant: encoders, set-point, joint state; its answer."""
    assert c.on_encoders(t, COUNTS, wall) == []
    assert c.on_setpoint(t, _sp(v), wall) == []
    (answer,) = c.on_joint_state(t, _state(), wall)
    return answer


@pytest.mark.parametrize("realtime", [False, True])
def test_the_second_of_set_point_and_joint_state_answers_the_instant(realtime):
    c = _instants(realtime)
    a = _follow(c, 0)
    assert a.stop is None and a.qdd_set is None and not a.late
    np.testing.assert_array_equal(a.qd_set, _sp())
    # other order: the joint state first, then the set-point
    c.on_encoders(PERIOD, COUNTS, 0.0)
    assert c.on_joint_state(PERIOD, _state(), 0.0) == []
    (a,) = c.on_setpoint(PERIOD, _sp(0.3), 0.0)
    assert a.stamp_ns == PERIOD and a.stop is None
    np.testing.assert_array_equal(a.qd_set, _sp(0.3))
    # measurements between control instants are no instants; a late duplicate is ignored
    assert c.on_joint_state(PERIOD + 4 * MS, _state(), 0.0) == []
    assert c.on_setpoint(PERIOD, _sp(), 0.0) == []


def test_start_up_holds_the_arm_with_a_warning_until_set_points_come():
    c = _instants(realtime=True)
    c.on_encoders(0, COUNTS, 0.0)
    (a,) = c.on_joint_state(0, _state(), 0.0)  # nothing to wait for
    assert a.stop == (WARN, "holding the arm: no velocity set-points yet")
    assert a.qdd_set is not None and c.stopped_since_ns == 0


def test_realtime_answers_a_late_set_point_at_the_next_measurement_with_the_last_one():
    c = _instants(realtime=True)
    _follow(c, 0, v=0.2)
    assert c.on_encoders(PERIOD, COUNTS, 0.0) == []
    assert c.on_joint_state(PERIOD, _state(), 0.0) == []  # waits for its set-point ...
    (a,) = c.on_encoders(PERIOD + 4 * MS, COUNTS, 0.0)  # ... until the next measurement
    assert a.stamp_ns == PERIOD and a.late and a.stop is None  # 12 ms old: not stale
    np.testing.assert_array_equal(a.qd_set, _sp(0.2))
    assert c.on_setpoint(PERIOD, _sp(0.5), 0.0) == []  # too late: answered
    assert c.late_answers == 1


def test_realtime_stops_the_arm_at_the_deadline_once_set_points_are_stale():
    c = _instants(realtime=True)
    _follow(c, 0)
    answers = []
    for k in range(1, 7):  # the pendulum controller is gone; joint states keep coming
        t = k * PERIOD
        answers += c.on_encoders(t, COUNTS, 0.0)
        answers += c.on_joint_state(t, _state(), 0.0)
        answers += c.on_encoders(t + 4 * MS, COUNTS, 0.0)
    assert [a.stamp_ns for a in answers] == [k * PERIOD for k in range(1, 7)]
    stopped = [a.stop is not None for a in answers]
    assert stopped == [False, False, False, False, True, True]  # 60 ms > stale_after
    assert answers[-1].stop[0] == ERROR and "set-points stale" in answers[-1].stop[1]
    # once stale, no deadline is waited for: the joint state answers at once
    c.on_encoders(7 * PERIOD, COUNTS, 0.0)
    assert len(c.on_joint_state(7 * PERIOD, _state(), 0.0)) == 1


def test_realtime_measures_the_arm_from_the_encoders_when_joint_states_are_stale():
    c = _instants(realtime=True)
    _follow(c, 0)
    out = []
    for k in range(1, 6):  # the derivator is gone; set-points stop too
        out += c.on_encoders(k * PERIOD, COUNTS, 0.0)
        out += c.on_encoders(k * PERIOD + 4 * MS, COUNTS, 0.0)
    assert [a.late for a in out] == [True, True, True, True, False]
    last = out[-1]  # stale at 60 ms: answered at once from the counts
    assert "joint states stale" in last.stop[1]
    np.testing.assert_allclose(last.q, (np.asarray(COUNTS) + 0.5) * RES)


def test_lockstep_waits_for_a_publishing_input_then_answers_after_the_timeout():
    c = _instants(realtime=False, answer_timeout=2.0)
    _follow(c, 0, wall=0.0)
    c.on_encoders(PERIOD, COUNTS, 1.0)
    assert c.on_joint_state(PERIOD, _state(), 1.0) == []
    assert c.on_encoders(PERIOD + 4 * MS, COUNTS, 1.0) == []  # no deadline in lockstep
    assert c.on_timer(2.5) == []
    (a,) = c.on_timer(3.1)
    assert a.stamp_ns == PERIOD and a.late
    # the set-points are silent now: the next joint state is answered at once
    c.on_encoders(2 * PERIOD, COUNTS, 3.2)
    assert len(c.on_joint_state(2 * PERIOD, _state(), 3.2)) == 1


def test_lockstep_measures_the_arm_from_the_encoders_at_once_once_joint_states_are_silent():
    c = _instants(realtime=False, answer_timeout=2.0)
    _follow(c, 0, wall=0.0)  # then the derivator dies
    assert c.on_encoders(PERIOD, COUNTS, 1.0) == []  # its joint state may be on its way
    (a,) = c.on_timer(3.1)
    assert a.stamp_ns == PERIOD and a.late
    # silent for answer_timeout: the next instants are answered from the counts at once,
    # before the joint states are stale in sim time (12 and 24 ms old < STALE)
    for k in (2, 3):
        (a,) = c.on_encoders(k * PERIOD, COUNTS, 3.2)
        assert a.stamp_ns == k * PERIOD and not a.late and a.stop is None
        np.testing.assert_allclose(a.q, (np.asarray(COUNTS) + 0.5) * RES)
    assert c.late_answers == 1
    # back (a derivator started again): its first joint state comes after the encoders
    # of its instant, answered without it; from the next instant on they are waited for
    assert len(c.on_encoders(4 * PERIOD, COUNTS, 3.3)) == 1
    assert c.on_joint_state(4 * PERIOD, _state(), 3.3) == []
    assert c.on_encoders(5 * PERIOD, COUNTS, 3.4) == []
    (a,) = c.on_joint_state(5 * PERIOD, _state(), 3.4)
    np.testing.assert_array_equal(a.q, _state()[0])


@pytest.mark.parametrize("halt", ["emergency_stop", "drive_fault"])
def test_an_emergency_stop_or_a_drive_fault_stops_the_arm_until_cleared(halt):
    c = _instants(realtime=True)
    _follow(c, 0)
    setattr(c, halt, True)
    a = _follow(c, PERIOD)
    assert a.stop[0] == ERROR and ("drive" if halt == "drive_fault" else "emergency") \
        in a.stop[1]
    assert c.stopped_since_ns == PERIOD
    setattr(c, halt, False)
    a = _follow(c, 2 * PERIOD)
    assert a.stop is None and c.stopped_since_ns == -1


def test_a_failed_velocity_loop_stops_the_arm_from_its_instant_on_for_good():
    c = _instants(realtime=True)
    following = _follow(c, 0, v=0.5)
    a = c.law_failed(following, "velocity loop 'mine' raised ZeroDivisionError")
    assert a.stamp_ns == 0 and a.stop[0] == ERROR
    assert "velocity loop 'mine' raised ZeroDivisionError: arm stopped" in a.stop[1]
    assert c.stopped_since_ns == 0
    np.testing.assert_array_equal(a.qd_set, [0.1] * 3)  # the ramp from the arm's speed
    assert np.all(a.qdd_set < 0.0)
    assert _follow(c, PERIOD).stop == a.stop  # latched: fresh inputs do not release it


def test_a_set_point_too_late_for_its_instant_is_still_the_newest_one_to_follow():
    c = _instants(realtime=True)
    c.on_encoders(0, COUNTS, 0.0)
    (held,) = c.on_joint_state(0, _state(), 0.0)  # start-up: no set-point yet
    assert held.stop[0] == WARN
    assert c.on_setpoint(0, _sp(0.4), 0.0) == []  # came after its instant was answered
    c.on_encoders(PERIOD, COUNTS, 0.0)
    c.on_joint_state(PERIOD, _state(), 0.0)
    (a,) = c.on_encoders(PERIOD + 4 * MS, COUNTS, 0.0)  # its own set-point is late
    assert a.stop is None
    np.testing.assert_array_equal(a.qd_set, _sp(0.4))


def test_lockstep_waits_for_the_first_set_point_of_a_matched_pendulum_controller():
    c = _instants(realtime=False)
    c.on_encoders(0, COUNTS, 0.0)
    c.setpoints_matched = lambda: True
    assert c.on_joint_state(0, _state(), 0.0) == []  # its first set-point is on its way
    c.setpoints_matched = lambda: False
    c.on_encoders(PERIOD, COUNTS, 0.0)
    assert len(c.on_joint_state(PERIOD, _state(), 0.0)) == 1  # none matched: at once
