"""The start-up's phases, each timed from the process's exec (twokpi-graph --verbose).

The origin is the process's start as the kernel recorded it, so that the interpreter's
start and the imports before main() are counted too, as a user waiting for `ready` sees.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable


def process_start(stat: str | None = None, ticks: int | None = None) -> float:
    """When this process started, in CLOCK_BOOTTIME seconds (/proc/self/stat's starttime,
    in clock ticks after boot; the command name before it may hold spaces)."""
    stat = stat if stat is not None else open("/proc/self/stat").read()
    fields = stat.rsplit(")", 1)[1].split()
    ticks = ticks if ticks is not None else os.sysconf("SC_CLK_TCK")
    return int(fields[19]) / ticks  # field 22 of the line; the 3rd after the name


class Phases:
    """Call with a phase's name when it ends: `say` gets its time since exec and since
    the previous phase. Without `say`, nothing is printed (no --verbose)."""

    def __init__(self, say: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = lambda: time.clock_gettime(time.CLOCK_BOOTTIME),
                 origin: float | None = None):
        self.say, self.clock = say, clock
        self.origin = process_start() if origin is None else origin
        self.last = self.origin

    def __call__(self, what: str) -> None:
        if self.say is None:
            return
        now = self.clock()
        self.say(f"{now - self.origin:6.2f} s  (+{now - self.last:5.2f})  {what}")
        self.last = now
