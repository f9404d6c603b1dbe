"""The simulator's real-time figures: periods, latencies, missed control instants."""

import pytest

from twokpi.sim.timing import TimingStats


def test_latency_is_measured_from_the_measurement_of_the_same_instant():
    stats = TimingStats()
    stats.measurement(10.000, 0, control=True)
    stats.command(10.0015, 0)
    stats.measurement(10.004, 4_000_000, control=False)
    stats.measurement(10.008, 8_000_000, control=False)
    stats.measurement(10.012, 12_000_000, control=True)
    stats.command(10.0125, 12_000_000)
    s = stats.summary()
    assert s["latency_s"]["n"] == 2
    assert s["latency_s"]["max"] == pytest.approx(0.0015)
    assert s["measurement_period_s"]["mean"] == pytest.approx(0.004)
    assert s["missed_control_instants"] == 0
    assert s["control_instants"] == 2


def test_a_command_after_the_next_measurement_is_a_missed_instant():
    stats = TimingStats()
    stats.measurement(0.0, 0, control=True)
    stats.measurement(0.004, 4_000_000, control=False)
    stats.command(0.005, 0)
    s = stats.summary()
    assert s["missed_control_instants"] == 1
    assert s["latency_s"]["n"] == 0


def test_a_command_for_an_unknown_stamp_is_ignored():
    stats = TimingStats()
    stats.measurement(0.0, 0, control=True)
    stats.command(0.001, 4_000_000)
    assert stats.summary()["latency_s"]["n"] == 0
