"""Sim time "now" for a node whose own callbacks hold it up: extrapolated from /clock.

A node on `use_sim_time` reads the newest /clock it has taken. Inside a long callback
(the planner's, planning and publishing a 1 MB reference) that value is stale, and in
lockstep the simulator runs several times faster than the wall clock meanwhile: a
start time set from it can already be past when the reference reaches the
controllers. This estimate adds what the simulator has run since the newest /clock
was taken, at the rate it has been running. The rate is measured over /clock messages
taken at most RUN_GAP apart; until then (a simulator paused, or driven step by step)
it is 0 and nothing is added. It errs late, which is safe for a start time: a
simulator that pauses after running is assumed to run on, for at most
MAX_EXTRAPOLATION.
"""

from __future__ import annotations

#: Longest wall time extrapolated past the newest /clock (ns).
MAX_EXTRAPOLATION_NS = 1_000_000_000
#: Wall time over which the simulator's rate is measured (ns).
RATE_WINDOW_NS = 200_000_000
#: Longest wall time between two /clock messages of a running simulator (ns).
RUN_GAP_NS = 50_000_000


class SimClockEstimate:
    def __init__(self) -> None:
        self.sim_ns: int | None = None  # newest /clock
        self.taken_ns = 0                # when it was taken (wall, ns)
        self.rate = 0.0                 # sim s per wall s, 0 until measured
        self._window_start: tuple[int, int] | None = None

    def on_clock(self, sim_ns: int, taken_ns: int) -> None:
        """A /clock message: its sim time and the wall time it was taken (both ns)."""
        if self.sim_ns is not None and (sim_ns < self.sim_ns
                                        or taken_ns - self.taken_ns > RUN_GAP_NS):
            # restarted, or paused meanwhile: measure anew
            self._window_start, self.rate = None, 0.0
        self.sim_ns, self.taken_ns = sim_ns, taken_ns
        if self._window_start is None:
            self._window_start = (sim_ns, taken_ns)
            return
        sim0, taken0 = self._window_start
        if taken_ns - taken0 >= RATE_WINDOW_NS:
            self.rate = (sim_ns - sim0) / (taken_ns - taken0)
            self._window_start = (sim_ns, taken_ns)

    def now_ns(self, wall_ns: int) -> int | None:
        """The simulator's time at wall time `wall_ns`; None before any /clock."""
        if self.sim_ns is None:
            return None
        elapsed = min(max(wall_ns - self.taken_ns, 0), MAX_EXTRAPOLATION_NS)
        return self.sim_ns + int(self.rate * elapsed)
