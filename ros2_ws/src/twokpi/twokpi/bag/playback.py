"""The timing of a replay, without ROS: clock ticks, pacing and progress display.

Playback follows the bag's log times (receive times). When the bag has no /clock of its
own, ticks of a generated /clock are merged into the message stream every
`period_ns` of bag time, each placed before the first message at or after it, so a
subscriber's sim time is never ahead of the message it gets and at most one period
behind. A bag that recorded /clock replays that one instead (never two clocks).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Iterable, Iterator, TextIO, Union

from twokpi.bag.reader import BagMessage

#: An event of the playback stream: a message, or a clock tick (its bag time in ns).
Event = Union[BagMessage, int]


def with_clock_ticks(messages: Iterable[BagMessage], period_ns: int) -> Iterator[Event]:
    """Messages in order with clock ticks every `period_ns`, starting at the first message."""
    if period_ns <= 0:
        raise ValueError(f"clock period must be positive, got {period_ns} ns")
    next_tick = None
    for message in messages:
        if next_tick is None:
            next_tick = message.log_time
        while next_tick <= message.log_time:
            yield next_tick
            next_tick += period_ns
        yield message


def event_time(event: Event) -> int:
    """Bag time of an event (ns)."""
    return event if isinstance(event, int) else event.log_time


@dataclass(frozen=True)
class Pacer:
    """Maps bag time (ns) to a monotonic wall deadline (s) at a playback rate."""

    rate: float
    bag_start: int
    wall_start: float

    def __post_init__(self):
        if not self.rate > 0:
            raise ValueError(f"playback rate must be positive, got {self.rate}")

    def deadline(self, bag_time: int) -> float:
        return self.wall_start + (bag_time - self.bag_start) * 1e-9 / self.rate


class Progress:
    """Shows playback progress: one updating line on a terminal, else periodic lines."""

    def __init__(self, start: int, end: int, stream: TextIO | None = None,
                 period: float = 5.0):
        self.start, self.end = start, end
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        # A terminal line is cheap to redraw; a log file only needs a line now and then.
        self.period = 0.1 if self.tty else period
        self._last = float("-inf")

    def line(self, bag_time: int, published: int) -> str:
        span = max(self.end - self.start, 1)
        done = (bag_time - self.start) / span
        return (f"[replay] {(bag_time - self.start) * 1e-9:8.2f} / {span * 1e-9:.2f} s "
                f"({100 * done:5.1f} %), {published} messages")

    def update(self, wall: float, bag_time: int, published: int) -> None:
        """Report if the display period has passed since the last report."""
        if wall - self._last < self.period:
            return
        self._last = wall
        if self.tty:
            self.stream.write("\r" + self.line(bag_time, published))
        else:
            self.stream.write(self.line(bag_time, published) + "\n")
        self.stream.flush()

    def finish(self, bag_time: int, published: int) -> None:
        """The final state, on its own line."""
        self.stream.write(("\r" if self.tty else "") + self.line(bag_time, published) + "\n")
        self.stream.flush()
