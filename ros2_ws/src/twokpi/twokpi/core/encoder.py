"""Incremental encoders with transition timestamps on a fast clock (paper §6.1).

Each joint's encoder reads count = floor(q / resolution). Between two physics samples
the angle is the cubic Hermite interpolant of the positions and velocities at both
ends; every count transition in between lies on a monotone piece of that cubic, and
the time of the last one is found by a safeguarded Newton iteration, then floored to
the transition clock (800 ns on the real robot) like a hardware latch would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_TIME_TOL = 1e-10  # s, far below the 800 ns tick


@dataclass(frozen=True)
class EncoderReading:
    """What the encoder interface gives at an instant, per joint.

    last_transition is the clock-quantized time (s) of the last count transition and
    last_direction its sign (+1 up, −1 down); NaN and 0 until the first transition.
    """

    counts: np.ndarray
    last_transition: np.ndarray
    last_direction: np.ndarray
    resolution: np.ndarray


def _hermite(q0, qd0, q1, qd1, h):
    # q(s) = c0 + c1 s + c2 s² + c3 s³ on s = (t − t0)/h in [0, 1].
    return (q0, h * qd0, 3.0 * (q1 - q0) - h * (2.0 * qd0 + qd1),
            2.0 * (q0 - q1) + h * (qd0 + qd1))


def _critical_points(c) -> list[float]:
    """Roots in (0, 1) of the cubic's derivative c1 + 2 c2 s + 3 c3 s², sorted."""
    a, b, k = 3.0 * c[3], 2.0 * c[2], c[1]
    if abs(a) <= 1e-12 * max(abs(b), abs(k), 1e-300):
        roots = [-k / b] if b != 0.0 else []
    else:
        disc = b * b - 4.0 * a * k
        if disc < 0.0:
            return []
        r = math.sqrt(disc)
        q = -0.5 * (b + math.copysign(r, b))
        roots = [q / a] + ([k / q] if q != 0.0 else [])
    return sorted(s for s in roots if 0.0 < s < 1.0)


def _cubic(c, s):
    return c[0] + s * (c[1] + s * (c[2] + s * c[3]))


def _crossing(c, level, lo, hi, v_lo, v_hi, s_tol) -> float:
    """The s in [lo, hi] where the monotone cubic (v_lo, v_hi at the ends) crosses `level`.

    Newton from the chord's crossing, falling back to bisection outside the bracket.
    """
    rising = v_hi > v_lo
    s = lo + (hi - lo) * (level - v_lo) / (v_hi - v_lo)
    for _ in range(100):
        f = _cubic(c, s) - level
        if (f < 0.0) == rising:
            lo = s
        else:
            hi = s
        slope = c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])
        step = s - f / slope if slope != 0.0 else lo - 1.0
        s_next = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(s_next - s) < s_tol or hi - lo < s_tol:
            return s_next
        s = s_next
    return s


class IncrementalEncoder:
    """Encoders of several joints, fed with the true motion once per physics step."""

    def __init__(self, resolution, clock_period: float, q_initial=None):
        """`resolution` (rad per count, one per joint); counts start at floor(q/res)."""
        self.resolution = np.atleast_1d(np.asarray(resolution, float)).copy()
        self.clock_period = float(clock_period)
        self._res_list = self.resolution.tolist()
        q = np.zeros_like(self.resolution) if q_initial is None else np.asarray(q_initial)
        # Plain lists: the update runs for every joint at every physics step.
        self._counts = np.floor(q / self.resolution).astype(np.int64).tolist()
        self._last_t = [math.nan] * len(self._res_list)
        self._last_dir = [0] * len(self._res_list)

    def update(self, t0: float, q0, qd0, t1: float, q1, qd1) -> None:
        """Register the motion from (t0, q0, q̇0) to (t1, q1, q̇1), one physics step.

        Handles any number of transitions, reversals inside the step and standstill.
        """
        self.update_floats(t0, *(x.tolist() if isinstance(x, np.ndarray)
                                 else np.asarray(x, float).tolist() for x in (q0, qd0)),
                           t1, *(x.tolist() if isinstance(x, np.ndarray)
                                 else np.asarray(x, float).tolist() for x in (q1, qd1)))

    def update_floats(self, t0: float, q0: list, qd0: list, t1: float, q1: list,
                      qd1: list) -> None:
        """`update` with lists of floats (the plant's per-step path, no conversions).

        The common case, no count transition and no reversal inside the step, costs a
        floor and the roots of the cubic's derivative (the test of _critical_points,
        inlined); a transition goes through the monotone pieces as before.
        """
        h = t1 - t0
        counts = self._counts
        floor = math.floor
        for j, (res, a0, v0, a1, v1) in enumerate(zip(self._res_list, q0, qd0, q1, qd1)):
            k_end = floor(a1 / res)
            counts[j] = k_end
            # _hermite and _critical_points, inlined
            c1 = h * v0
            c2 = 3.0 * (a1 - a0) - h * (2.0 * v0 + v1)
            c3 = 2.0 * (a0 - a1) + h * (v0 + v1)
            qa, qb = 3.0 * c3, 2.0 * c2
            if abs(qa) <= 1e-12 * max(abs(qb), abs(c1), 1e-300):
                roots = (-c1 / qb,) if qb != 0.0 else ()
            else:
                disc = qb * qb - 4.0 * qa * c1
                if disc < 0.0:
                    roots = ()
                else:
                    r = math.sqrt(disc)
                    qq = -0.5 * (qb + math.copysign(r, qb))
                    roots = (qq / qa, c1 / qq) if qq != 0.0 else (qq / qa,)
            inner = sorted(x for x in roots if 0.0 < x < 1.0) if roots else roots
            if not inner and floor(a0 / res) == k_end:
                continue
            self._transition(j, res, t0, h, (a0, c1, c2, c3), inner, a0, a1)

    def _transition(self, j, res, t0, h, c, inner, a0, a1) -> None:
        knots = [0.0, *inner, 1.0]
        values = [a0, *(_cubic(c, s) for s in inner), a1]
        # Walk the monotone pieces backwards: only the last transition is kept.
        for i in range(len(knots) - 2, -1, -1):
            k_start, k_stop = (math.floor(values[i] / res), math.floor(values[i + 1] / res))
            if k_start == k_stop:
                continue
            rising = k_stop > k_start
            level = (k_stop if rising else k_stop + 1) * res
            s = _crossing(c, level, knots[i], knots[i + 1], values[i], values[i + 1],
                          _TIME_TOL / h)
            self._last_t[j] = math.floor((t0 + s * h) / self.clock_period) * self.clock_period
            self._last_dir[j] = 1 if rising else -1
            break

    def reading(self) -> EncoderReading:
        """A copy of the current counts and last transitions."""
        return EncoderReading(np.array(self._counts, dtype=np.int64),
                              np.array(self._last_t, dtype=float),
                              np.array(self._last_dir, dtype=np.int8), self.resolution.copy())
