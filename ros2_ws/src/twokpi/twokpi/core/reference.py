"""The planned reference of a manoeuvre, as both controllers consume it (paper §4).

A `Reference` is a uniform sampling of the flat output H (and its derivatives up to
order 4) with everything the controllers need derived from it once by the planner:
the pendulum direction u, the signed arc-length rate ṡ_r, the suspension point S,
the joint angles and the reference torques. Nothing here imports rclpy; the ROS
message `twokpi_interfaces/ReferenceTrajectory` is a flat copy of these arrays.

Outside [0, duration] the reference holds the rest state it starts or ends in, so a
controller can sample it at any time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Arrays of shape (N, 3) indexed by sample.
VECTOR_FIELDS = ("h", "h_d1", "h_d2", "h_d3", "h_d4", "u", "u_d1", "s", "v_s", "a_s")
#: Arrays of shape (N, n_joints) or (N, n_actuated).
JOINT_FIELDS = ("q", "q_d1", "q_d2")
EFFORT_FIELDS = ("effort",)
#: Nanoseconds per second: stamps and start times are integer ns.
NS = 1_000_000_000


#: The fields of a ReferenceSample besides t.
SAMPLE_FIELDS = ("h", "h_d1", "h_d2", "u", "u_d1", "s_r_dot", "s", "v_s", "a_s", "q", "q_d1",
                 "q_d2", "effort")
#: The rates among them: zero outside [0, duration], where the reference holds still.
_RATES = frozenset(("h_d1", "h_d2", "u_d1", "v_s", "a_s", "q_d1", "q_d2"))


class ReferenceSample:
    """The reference at one instant; `t` is relative to the manoeuvre start.

    Given every field (SAMPLE_FIELDS) by keyword, or made by `Reference.sample`, which
    interpolates a field on its first use only: the controllers read a few of the
    thirteen at each measurement, and each costs several numpy operations.
    """

    def __init__(self, t: float, **fields):
        missing = set(SAMPLE_FIELDS) - set(fields)
        if missing or len(fields) != len(SAMPLE_FIELDS):
            raise TypeError(f"ReferenceSample needs exactly the fields {SAMPLE_FIELDS}")
        self.t = t
        self._grid = None
        self.__dict__.update(fields)

    @classmethod
    def interpolated(cls, ref: Reference, t_rel: float, k: int, w: float, at_rest: bool):
        sample = cls.__new__(cls)
        sample.t = float(t_rel)
        sample._grid = (ref, k, w, at_rest)
        return sample

    def __getattr__(self, name: str):
        grid = self.__dict__.get("_grid")
        if grid is None or name not in SAMPLE_FIELDS:
            raise AttributeError(name)
        ref, k, w, at_rest = grid
        a = getattr(ref, name)
        if at_rest and name in _RATES:
            value = np.zeros(a.shape[1])
        elif len(a) == 1:
            value = a[0].copy()
        else:
            value = (1.0 - w) * a[k] + w * a[k + 1]
        if name == "u":
            value /= np.linalg.norm(value)
        elif name == "s_r_dot":
            value = float(value)
        setattr(self, name, value)
        return value


@dataclass
class Reference:
    """A manoeuvre sampled every `sample_period` seconds from t = 0 to t[-1] = duration.

    `t_c` lists the times where H is in free fall (V̇_H = g) and u changes branch;
    `s_c` is the normalised crossing time of the first swing (paper §4).
    """

    maneuver: str
    sample_period: float
    radius: float
    l_h: float
    g: float
    t_c: tuple[float, ...]
    s_c: float
    t: np.ndarray
    h: np.ndarray
    h_d1: np.ndarray
    h_d2: np.ndarray
    h_d3: np.ndarray
    h_d4: np.ndarray
    u: np.ndarray
    u_d1: np.ndarray
    s_r_dot: np.ndarray
    s: np.ndarray
    v_s: np.ndarray
    a_s: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    q_d1: np.ndarray
    q_d2: np.ndarray
    effort_joint_names: tuple[str, ...]
    effort: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def __len__(self) -> int:
        return len(self.t)

    def sample(self, t_rel: float) -> ReferenceSample:
        """Linear interpolation between grid samples; u is renormalised."""
        n = len(self.t)
        x = min(max(t_rel, 0.0), self.duration) / self.sample_period
        k = min(int(x), n - 2) if n > 1 else 0
        w = x - k if n > 1 else 0.0

        return ReferenceSample.interpolated(self, t_rel, k, w,
                                            t_rel < 0.0 or t_rel > self.duration)
