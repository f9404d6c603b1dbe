"""Real-time figures of the simulator: what a control engineer checks first.

- measurement period achieved (wall clock between two measurement publications);
- sensor-to-torque latency: wall time from publishing the measurement of a control
  instant to applying the effort command stamped with that instant;
- missed control instants: control instants whose command had not been applied when
  the next measurement was taken (the previous torque was held instead).
"""

from __future__ import annotations

from collections import deque

import numpy as np

#: Samples kept for the percentiles (about a minute at 250 Hz).
WINDOW = 15000


def _percentiles(values) -> dict:
    if not values:
        return {"n": 0}
    a = np.asarray(values)
    return {"n": int(a.size), "mean": float(a.mean()), "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class TimingStats:
    """Fed by the simulator node with wall times (s) and measurement stamps (ns)."""

    def __init__(self):
        self.periods: deque[float] = deque(maxlen=WINDOW)
        self.latencies: deque[float] = deque(maxlen=WINDOW)
        self.missed = 0
        self.control_instants = 0
        self._last_wall: float | None = None
        self._pending: dict[int, float] = {}

    def measurement(self, wall: float, stamp_ns: int, control: bool) -> None:
        """A measurement was published; `control` if a command is due for it."""
        if self._last_wall is not None:
            self.periods.append(wall - self._last_wall)
        self._last_wall = wall
        self.missed += len(self._pending)
        self._pending.clear()
        if control:
            self.control_instants += 1
            self._pending[stamp_ns] = wall

    def command(self, wall: float, stamp_ns: int) -> None:
        """A command stamped with measurement `stamp_ns` was applied."""
        published = self._pending.pop(stamp_ns, None)
        if published is not None:
            self.latencies.append(wall - published)

    def summary(self) -> dict:
        return {"measurement_period_s": _percentiles(self.periods),
                "latency_s": _percentiles(self.latencies),
                "missed_control_instants": self.missed,
                "control_instants": self.control_instants}
