"""Checks a manoeuvre request and a planned reference before it is handed out (§4, §6.1).

Every failure raises PlanError with a message for the user: which limit, by how much,
at what time of the manoeuvre.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Manoeuvres the planner knows (paper Fig. 2: swing_up; Fig. 3: up_hold_down).
MANEUVERS = ("swing_up", "swing_down", "up_hold_down", "hold_down", "hold_up")
#: A plan longer than this many samples is refused (memory, and a typo in hold_time).
MAX_SAMPLES = 1_000_000
#: Coarsest grid accepted (s): a 1.2 s swing needs tens of samples to be followed.
MAX_SAMPLE_PERIOD = 0.05


class PlanError(ValueError):
    """A manoeuvre that cannot or must not be planned; str() is the user-facing reason."""


def _finite(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise PlanError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise PlanError(f"{name} must be finite, got {x}")
    return x


def check_request(maneuver: str, radius: float, hold_time: float, start_delay: float,
                  sample_period: float) -> None:
    """Reject an unknown manoeuvre or a bad number before any computation (§4)."""
    if maneuver not in MANEUVERS:
        raise PlanError(f"unknown manoeuvre {maneuver!r}; choose one of {', '.join(MANEUVERS)}")
    if _finite("radius", radius) <= 0.0:
        raise PlanError(f"radius must be > 0 m, got {radius} m")
    if _finite("hold_time", hold_time) < 0.0:
        raise PlanError(f"hold_time must be >= 0 s, got {hold_time} s")
    if maneuver in ("hold_down", "hold_up") and hold_time == 0.0:
        raise PlanError(f"{maneuver} needs a hold_time > 0 s")
    if _finite("start_delay", start_delay) < 0.0:
        raise PlanError(f"start_delay must be >= 0 s, got {start_delay} s")
    if not 0.0 < _finite("sample_period", sample_period) <= MAX_SAMPLE_PERIOD:
        raise PlanError(f"sample_period must be > 0 s and <= {MAX_SAMPLE_PERIOD} s, "
                        f"got {sample_period} s")


def check_sample_count(duration: float, sample_period: float) -> None:
    """Refuse a grid of more than MAX_SAMPLES samples."""
    n = duration / sample_period
    if n > MAX_SAMPLES:
        raise PlanError(f"the plan would have {n:.0f} samples ({duration:.1f} s every "
                        f"{sample_period} s), more than the {MAX_SAMPLES} allowed")


def check_limit(t: np.ndarray, values: np.ndarray, limits: Sequence[float],
                names: Sequence[str], what: str, unit: str) -> None:
    """Raise if any |values[:, j]| exceeds limits[j]; report the worst excess (§6.1).

    `values` has shape (N, len(names)); an infinite or NaN limit means none.
    """
    mag = np.abs(values)
    lim = np.array([x if x is not None and math.isfinite(x) else np.inf for x in limits])
    excess = mag - lim
    if not np.any(excess > 0.0):
        return
    k, j = np.unravel_index(np.argmax(np.where(excess > 0.0, excess / lim, -np.inf)), excess.shape)
    raise PlanError(f"{what} of {names[j]} reaches {mag[k, j]:.4g} {unit} at t = {t[k]:.3f} s, "
                    f"beyond its limit of {lim[j]:.4g} {unit} by {excess[k, j]:.3g} {unit} "
                    f"({100.0 * excess[k, j] / lim[j]:.0f} %)")


def check_finite(t: np.ndarray, values: np.ndarray, what: str) -> None:
    """Raise if a planned quantity is not finite (a bug or a degenerate request)."""
    bad = ~np.isfinite(values.reshape(len(t), -1)).all(axis=1)
    if np.any(bad):
        raise PlanError(f"{what} is not finite at t = {t[np.argmax(bad)]:.3f} s")


def check_range(t: np.ndarray, q: np.ndarray, lower: Sequence[float], upper: Sequence[float],
                names: Sequence[str]) -> None:
    """Raise if a joint angle leaves [lower, upper] (the URDF joint limits, §6.1)."""
    below, above = np.asarray(lower) - q, q - np.asarray(upper)
    excess = np.maximum(below, above)
    if not np.any(excess > 0.0):
        return
    k, j = np.unravel_index(np.argmax(excess), excess.shape)
    side, bound = ("below", lower[j]) if below[k, j] > 0.0 else ("above", upper[j])
    raise PlanError(f"the angle of {names[j]} reaches {q[k, j]:.4g} rad at t = {t[k]:.3f} s, "
                    f"{side} its limit of {bound:.4g} rad by {excess[k, j]:.3g} rad")
