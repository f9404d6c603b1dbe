"""A manoeuvre as a sequence of rests and swings of the flat output H (paper §4, Fig. 3).

A swing down is the time reversal of a swing up, H_down(t) = H_up(T − t), so
H_down^(n)(t) = (−1)^n H_up^(n)(T − t); rests hold H still at the bottom or the top of
the circle. Since α^(1..4) vanish at both ends, H is C⁴ across every junction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .direction import CROSSING_TERMS, CROSSING_WINDOW, Crossing
from .flat_output import crossing_s, swing_up_derivatives

#: Segment kinds: which side u is on at the start and at the end (−1 hanging, +1 upright).
SIDES = {"rest_down": (-1, -1), "rest_up": (1, 1), "swing_up": (-1, 1), "swing_down": (1, -1)}


@dataclass(frozen=True)
class Segment:
    """One piece of a manoeuvre: `kind` (a key of SIDES) over [start, start + duration]."""

    kind: str
    start: float
    duration: float

    @property
    def end(self) -> float:
        """Time at which the segment ends (s)."""
        return self.start + self.duration


@dataclass(frozen=True)
class Timeline:
    """Consecutive segments of one manoeuvre on the circle of centre c and radius r (§4).

    `swing_time` is the duration T of every swing.
    """

    segments: tuple[Segment, ...]
    radius: float
    swing_time: float
    centre: np.ndarray

    @property
    def duration(self) -> float:
        """Total duration of the manoeuvre (s)."""
        return self.segments[-1].end

    @property
    def initial_side(self) -> int:
        """−1 if the pendulum starts hanging, +1 if it starts upright."""
        return SIDES[self.segments[0].kind][0]

    def crossing_times(self) -> tuple[float, ...]:
        """Every t_c where H is in free fall (§4): s_c·T into a swing up, (1 − s_c)·T down."""
        s_c = crossing_s()
        offset = {"swing_up": s_c, "swing_down": 1.0 - s_c}
        return tuple(seg.start + offset[seg.kind] * self.swing_time
                     for seg in self.segments if seg.kind in offset)

    def h_derivatives(self, t: np.ndarray, order: int) -> np.ndarray:
        """H^(n)(t) for n = 0..order, shape (order + 1, len(t), 3) (§4).

        A time on a junction belongs to the later segment; both agree there to order 4.
        Times past the end (by round-off of the grid) hold the final rest.
        """
        t = np.asarray(t, dtype=float)
        h = np.zeros((order + 1, len(t), 3))
        for k, seg in enumerate(self.segments):
            last = k == len(self.segments) - 1
            mask = (t >= seg.start) & (last | (t < seg.end))
            if not np.any(mask):
                continue
            tau = np.clip(t[mask] - seg.start, 0.0, seg.duration)
            if seg.kind == "swing_up":
                h[:, mask] = swing_up_derivatives(tau, self.radius, self.swing_time, order,
                                                  self.centre)
            elif seg.kind == "swing_down":
                rev = swing_up_derivatives(self.swing_time - tau, self.radius, self.swing_time,
                                           order, self.centre)
                h[:, mask] = rev * ((-1.0) ** np.arange(order + 1))[:, None, None]
            else:
                h[0, mask] = self.centre + [0.0, 0.0, self.radius * SIDES[seg.kind][0]]
        return h

    def crossings(self, terms: int = CROSSING_TERMS) -> tuple[Crossing, ...]:
        """The crossings with their Taylor coefficients D_k = H^(k+2)(t_c), k = 1..terms."""
        out = []
        for t_c in self.crossing_times():
            h = self.h_derivatives(np.array([t_c]), terms + 2)
            out.append(Crossing(t_c=t_c, d=h[3:, 0, :].copy(),
                                window=CROSSING_WINDOW * self.swing_time))
        return tuple(out)
