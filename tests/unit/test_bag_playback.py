"""Replay timing without ROS: clock ticks merged into the stream, pacing, progress."""

from __future__ import annotations

import io

import pytest

from twokpi.bag.playback import Pacer, Progress, event_time, with_clock_ticks
from twokpi.bag.reader import BagMessage


def _msg(t: int) -> BagMessage:
    return BagMessage("/x", "std_msgs/msg/Empty", t, t, b"")


def test_each_message_follows_a_tick_at_most_one_period_older():
    messages = [_msg(t) for t in (100, 101, 105, 130)]
    events = list(with_clock_ticks(messages, 10))
    assert [e if isinstance(e, int) else ("msg", e.log_time) for e in events] == [
        100, ("msg", 100), ("msg", 101), ("msg", 105), 110, 120, 130, ("msg", 130)]
    assert [event_time(e) for e in events] == sorted(event_time(e) for e in events)
    assert list(with_clock_ticks([], 10)) == []
    with pytest.raises(ValueError):
        list(with_clock_ticks(messages, 0))


def test_pacer_scales_bag_time_by_the_rate():
    pacer = Pacer(rate=2.0, bag_start=5_000_000_000, wall_start=100.0)
    assert pacer.deadline(5_000_000_000) == 100.0
    assert pacer.deadline(7_000_000_000) == pytest.approx(101.0)
    with pytest.raises(ValueError):
        Pacer(rate=0.0, bag_start=0, wall_start=0.0)


def test_progress_prints_periodic_lines_when_not_a_terminal():
    out = io.StringIO()
    progress = Progress(start=0, end=10_000_000_000, stream=out, period=5.0)
    progress.update(0.0, 0, 0)
    progress.update(1.0, 1_000_000_000, 10)  # within the period: nothing
    progress.update(5.0, 5_000_000_000, 50)
    progress.finish(10_000_000_000, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and "\r" not in out.getvalue()
    assert lines[1] == "[replay]     5.00 / 10.00 s ( 50.0 %), 50 messages"
    assert lines[2].endswith("(100.0 %), 100 messages")


def test_progress_redraws_one_line_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    progress = Progress(start=0, end=1_000_000_000, stream=out)
    progress.update(0.0, 0, 0)
    progress.update(1.0, 500_000_000, 5)
    progress.finish(1_000_000_000, 10)
    assert out.getvalue().count("\n") == 1 and out.getvalue().count("\r") == 3
