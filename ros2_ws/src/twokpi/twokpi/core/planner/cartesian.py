"""The Cartesian reference of a manoeuvre: H, u, ṡ_r and S on a uniform grid (§3-4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .direction import pendulum_direction
from .timeline import Timeline


@dataclass(frozen=True)
class CartesianReference:
    """Samples of the flat output and of what follows from it without the robot model.

    h_d[n] is H^(n) (n = 0..4); w = V̇_H − g; u, u_d1, u_d2 the pendulum direction and
    its rates; s_r_dot = u·w; s, v_s, a_s = S and its first two derivatives.
    """

    t: np.ndarray
    h_d: np.ndarray
    u: np.ndarray
    u_d1: np.ndarray
    u_d2: np.ndarray
    s_r_dot: np.ndarray
    s: np.ndarray
    v_s: np.ndarray
    a_s: np.ndarray


def cartesian_reference(timeline: Timeline, t: np.ndarray, g: float,
                        l_h: float) -> CartesianReference:
    """Evaluate the reference at times `t` (§3-4).

    u = ±(V̇_H − g)/|V̇_H − g| (smooth through each t_c), the signed arc-length rate
    ṡ_r = u·(V̇_H − g) (§5.2: ds_r = ±|V̇_H − g| dt; −g hanging, +g upright, 0 at t_c),
    and S = H − l_H u with V_S = V_H − l_H u̇, V̇_S = V̇_H − l_H ü.
    """
    h_d = timeline.h_derivatives(t, 4)
    w = h_d[2] - np.array([0.0, 0.0, -g])
    u, u_d1, u_d2 = pendulum_direction(t, w, h_d[3], h_d[4], timeline.initial_side,
                                       timeline.crossings())
    return CartesianReference(
        t=t, h_d=h_d, u=u, u_d1=u_d1, u_d2=u_d2,
        s_r_dot=np.sum(u * w, axis=1),
        s=h_d[0] - l_h * u, v_s=h_d[1] - l_h * u_d1, a_s=h_d[2] - l_h * u_d2,
    )
