"""What a closed-loop run logs, and the figures it is judged by (paper Fig. 3).

Both harnesses (reduced model, pybullet plant) fill a `ManeuverLog` at every control
instant. The figures: max |H − H^r| in each phase of the manoeuvre, the largest angle
from upright during the hold, the angle from hanging at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.reference import Reference

#: |V_H^r| and |A^r| below which the reference counts as at rest (m/s, m/s²).
REST_TOLERANCE = 1e-6


def phase_windows(reference: Reference) -> dict[str, tuple[float, float]]:
    """Named time windows (relative to the manoeuvre) read from the reference itself.

    Runs of motion of H^r are swings (swing_up if u^r goes from hanging to upright);
    rests between them are "hold"; before t = 0 is "before", after the end "after".
    """
    moving = ((np.linalg.norm(reference.h_d1, axis=1) > REST_TOLERANCE)
              | (np.linalg.norm(reference.h_d2, axis=1) > REST_TOLERANCE))
    t = reference.t
    windows = {"before": (-np.inf, 0.0)}
    edges = np.flatnonzero(np.diff(moving.astype(int))) + 1
    bounds = np.concatenate([[0], edges, [len(t)]])
    rest_count = 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        t0, t1 = t[a], t[min(b, len(t) - 1)]
        if moving[a]:
            kind = "swing_up" if reference.s_r_dot[a] < reference.s_r_dot[b - 1] else "swing_down"
            name = kind if kind not in windows else f"{kind}_{len(windows)}"
        else:
            rest_count += 1
            if a == 0 or b == len(t):
                continue  # rests at the ends belong to "before" and "after"
            name = "hold" if "hold" not in windows else f"hold_{rest_count}"
        windows[name] = (t0, t1)
    windows["after"] = (reference.duration, np.inf)
    return windows


@dataclass
class ManeuverLog:
    """Arrays sampled at the control instants; t is relative to the manoeuvre start."""

    reference: Reference
    t: np.ndarray
    h: np.ndarray
    h_ref: np.ndarray
    v_h: np.ndarray
    v_h_ref: np.ndarray
    u: np.ndarray
    xi: np.ndarray
    zeta: np.ndarray
    v_set: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def angle_from_up(self) -> np.ndarray:
        """Angle of u from the upward vertical (rad): 0 upright, π hanging."""
        return np.arccos(np.clip(self.u[:, 2], -1.0, 1.0))

    @property
    def position_error(self) -> np.ndarray:
        return np.linalg.norm(self.h - self.h_ref, axis=1)

    def summary(self) -> dict:
        """max |H − H^r| per phase (m), hold angle (max from upright, deg), final angle
        from hanging (deg), and whether the run stayed finite."""
        out = {"finite": bool(np.all(np.isfinite(self.h)))}
        err = self.position_error
        for name, (t0, t1) in phase_windows(self.reference).items():
            mask = (self.t >= t0) & (self.t < t1)
            out[f"max_error_{name}"] = float(np.max(err[mask])) if np.any(mask) else np.nan
            if name.startswith("hold") and np.any(mask):
                out[f"max_angle_{name}_deg"] = float(np.degrees(np.max(self.angle_from_up[mask])))
        out["final_angle_from_hanging_deg"] = float(np.degrees(np.pi - self.angle_from_up[-1]))
        out["final_angle_from_up_deg"] = float(np.degrees(self.angle_from_up[-1]))
        return out
