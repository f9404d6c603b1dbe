"""The planner's sim-time estimate (core/sim_clock.py)."""

from twokpi.core.sim_clock import MAX_EXTRAPOLATION_NS, SimClockEstimate

MS = 1_000_000


def _running(rate: float, until_ms: int = 1000) -> SimClockEstimate:
    """/clock every 4 ms of sim time from a simulator running at `rate` x wall time."""
    clock = SimClockEstimate()
    for k in range(0, int(until_ms * rate), 4):
        clock.on_clock(k * MS, int(k * MS / rate))
    return clock


def test_no_estimate_before_any_clock():
    assert SimClockEstimate().now_ns(123) is None


def test_a_simulator_stepped_now_and_then_is_not_extrapolated():
    clock = SimClockEstimate()
    for k in range(5):  # a step every 300 ms of wall time
        clock.on_clock(k * 4 * MS, k * 300 * MS)
        assert clock.now_ns(k * 300 * MS + 100 * MS) == k * 4 * MS


def test_a_stale_clock_is_extrapolated_at_the_simulators_rate():
    clock = _running(rate=3.0)
    assert abs(clock.rate - 3.0) < 0.02
    # 100 ms of wall time after the newest /clock was sent: 300 ms of sim time later
    assert abs(clock.now_ns(clock.taken_ns + 100 * MS) - (clock.sim_ns + 300 * MS)) < 3 * MS


def test_extrapolation_is_bounded_and_never_goes_back():
    clock = _running(rate=2.0)
    far = clock.now_ns(clock.taken_ns + 60_000 * MS)
    assert far - clock.sim_ns <= int(clock.rate * MAX_EXTRAPOLATION_NS)
    assert clock.now_ns(clock.taken_ns - 5 * MS) == clock.sim_ns


def test_a_restarted_simulator_is_measured_anew():
    clock = _running(rate=3.0)
    sent = clock.taken_ns
    for k in range(0, 1000, 4):  # back from 0 at real time
        clock.on_clock(k * MS, sent + k * MS)
    assert abs(clock.rate - 1.0) < 0.02
    clock.on_clock(clock.sim_ns + 4 * MS, clock.taken_ns + 10_000 * MS)  # after a pause
    assert clock.rate == 0.0
