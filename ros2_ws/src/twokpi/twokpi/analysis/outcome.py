"""The outcome of a manoeuvre, judged from the pendulum controller's own data.

Success (the project's criteria, after paper Fig. 3): while the pendulum should be
upright and at rest, it stays within `tolerance` (2°) of the upward vertical; and a
manoeuvre that ends hanging ends within `tolerance` of the downward vertical. A run
whose samples leave a gap longer than MAX_GAP (from the start on) is judged from
incomplete data and fails, whatever the samples it has say.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

TOLERANCE = math.radians(2.0)
#: Time over which "at the end" is judged (s).
FINAL_WINDOW = 0.5
#: Longest stretch of manoeuvre time without a sample that still counts as complete
#: data (s): four control periods.
MAX_GAP = 0.05


def phases(maneuver: str, swing_time: float, hold_time: float) -> list[tuple[str, float, float]]:
    """(name, start, end) of each phase in manoeuvre time; 'after' runs to infinity."""
    T, h = swing_time, hold_time
    table = {
        "swing_up": [("swing_up", 0.0, T), ("hold_up", T, math.inf)],
        "swing_down": [("swing_down", 0.0, T), ("after", T, math.inf)],
        "up_hold_down": [("swing_up", 0.0, T), ("hold_up", T, T + h),
                         ("swing_down", T + h, 2 * T + h), ("after", 2 * T + h, math.inf)],
        "hold_down": [("hold_down", 0.0, h), ("after", h, math.inf)],
        "hold_up": [("hold_up", 0.0, math.inf)],
    }
    return table[maneuver]


def swing_time_of(maneuver: str, duration: float, hold_time: float) -> float:
    """The duration T of each swing, from the manoeuvre's total duration."""
    swings = {"swing_up": 1, "swing_down": 1, "up_hold_down": 2}.get(maneuver, 0)
    held = hold_time if maneuver == "up_hold_down" else 0.0
    return (duration - held) / swings if swings else 0.0


@dataclass
class Outcome:
    """Accumulates (t, angle from up, |H − H^r|, torques) samples of one manoeuvre."""

    maneuver: str
    swing_time: float
    hold_time: float
    duration: float
    tolerance: float = TOLERANCE
    t: list = field(default_factory=list)
    angle_from_up: list = field(default_factory=list)
    position_error: list = field(default_factory=list)
    max_torque: np.ndarray | None = None

    def add(self, t_rel: float, angle_from_up: float, position_error: float) -> None:
        self.t.append(t_rel)
        self.angle_from_up.append(angle_from_up)
        self.position_error.append(position_error)

    def add_torque(self, effort) -> None:
        effort = np.abs(np.asarray(effort, dtype=float))
        self.max_torque = effort if self.max_torque is None else np.maximum(self.max_torque, effort)

    def summary(self) -> dict:
        t = np.asarray(self.t)
        up = np.asarray(self.angle_from_up)
        err = np.asarray(self.position_error)
        out: dict = {"maneuver": self.maneuver, "max_position_error": {}, "samples": len(t)}
        ok = len(t) > 0 and t.max() >= self.duration
        if len(t):
            gap = float(np.diff(np.sort(np.append(t, 0.0))).max())
            out["largest_gap"] = gap
            if gap > MAX_GAP:
                ok = False
                out["message"] = (f"judged from incomplete data: {gap:.3f} s without a "
                                  "pendulum state")
        for name, start, end in phases(self.maneuver, self.swing_time, self.hold_time):
            sel = (t >= start) & (t <= end)
            if not sel.any():
                continue
            out["max_position_error"][name] = float(err[sel].max())
            if name == "hold_up":
                worst = float(up[sel].max())
                out["max_angle_from_up_in_hold_deg"] = math.degrees(worst)
                ok &= worst < self.tolerance
        if self.maneuver in ("swing_down", "up_hold_down", "hold_down") and len(t):
            final = (t >= t.max() - FINAL_WINDOW) & (t >= self.duration)
            worst = float((math.pi - up[final]).max()) if final.any() else math.pi
            out["final_angle_from_down_deg"] = math.degrees(worst)
            ok &= worst < self.tolerance
        if len(t):
            out["final_angle_from_up_deg"] = math.degrees(up[-1])
        if self.max_torque is not None:
            out["max_abs_torque"] = self.max_torque.tolist()
        out["success"] = bool(ok)
        return out
