"""The pendulum direction u from the flat output, smooth through free fall (§3-4).

u is the unit vector from S to H, colinear with w = V̇_H − g (§3). Hanging at rest
w = +9.81 k and u = −k, so u = −w/|w| on the hanging side and +w/|w| upright (the
printed §3 has these two signs swapped). Away from a crossing u = b·sign(t − t_c)·w/|w|,
with b = +1 on a swing up and b = −1 on a swing down. At t_c, w = 0 (free fall) and
the formula is 0/0; there w(t_c + τ) = τ·v(τ), v(τ) = Σ_k τ^(k−1) D_k / k! with
D_k = H^(k+2)(t_c), so u = b·v/|v| is smooth (§4, "by Taylor's theorem"). Inside the
window |τ| < CROSSING_WINDOW·T the series is used, outside the direct formula.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Half-width of the Taylor window around t_c, as a fraction of the swing time T
#: (0.02 s for T = 1.238 s; both errors below scale with τ/T, so this holds for any r).
#: Wide enough that the direct formula's cancellation in V̇_H − g costs < 1e-10 on ü at
#: the edge, narrow enough that CROSSING_TERMS terms of the series reach round-off there.
CROSSING_WINDOW = 0.016
#: Number of Taylor coefficients D_1..D_K of w at t_c (needs H up to order K + 2).
CROSSING_TERMS = 14


def normalise_with_rates(w: np.ndarray, w_d1: np.ndarray,
                         w_d2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n = w/|w| and its first two time derivatives, row-wise on (N, 3) arrays (§3).

    With ρ = |w|, w = ρn: ρ̇ = n·ẇ, ṅ = (ẇ − ρ̇n)/ρ, ρ̈ = ṅ·ẇ + n·ẅ,
    n̈ = (ẅ − ρ̈n − 2ρ̇ṅ)/ρ.
    """
    rho = np.linalg.norm(w, axis=-1, keepdims=True)
    n = w / rho
    rho_d1 = np.sum(n * w_d1, axis=-1, keepdims=True)
    n_d1 = (w_d1 - rho_d1 * n) / rho
    rho_d2 = np.sum(n_d1 * w_d1 + n * w_d2, axis=-1, keepdims=True)
    n_d2 = (w_d2 - rho_d2 * n - 2.0 * rho_d1 * n_d1) / rho
    return n, n_d1, n_d2


def crossing_series(tau: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """v(τ) = w(t_c + τ)/τ and its τ-derivatives from D_k = H^(k+2)(t_c) (§4).

    `d` has shape (K, 3) holding D_1..D_K. v = Σ τ^(k−1) D_k/k!,
    v̇ = Σ (k−1) τ^(k−2) D_k/k!, v̈ = Σ (k−1)(k−2) τ^(k−3) D_k/k!.
    """
    tau = np.asarray(tau, dtype=float)[:, None]
    v, v_d1, v_d2 = (np.zeros((tau.shape[0], 3)) for _ in range(3))
    for k in range(len(d), 0, -1):  # smallest terms first, to limit round-off
        c = d[k - 1] / math.factorial(k)
        v += c * tau ** (k - 1)
        if k >= 2:
            v_d1 += (k - 1) * c * tau ** (k - 2)
        if k >= 3:
            v_d2 += (k - 1) * (k - 2) * c * tau ** (k - 3)
    return v, v_d1, v_d2


@dataclass(frozen=True)
class Crossing:
    """A free-fall instant t_c, the Taylor coefficients D_k = H^(k+2)(t_c) (§4), and the
    half-width (s) of the window where the series replaces the direct formula."""

    t_c: float
    d: np.ndarray
    window: float


def pendulum_direction(t: np.ndarray, w: np.ndarray, w_d1: np.ndarray, w_d2: np.ndarray,
                       initial_side: int, crossings: Sequence[Crossing]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, u̇, ü along a manoeuvre from w = V̇_H − g and its two derivatives (§3-4).

    `initial_side` is −1 if the pendulum starts hanging (u = −w/|w|), +1 if upright
    (u = +w/|w|); the side flips at each crossing (given in time order). Near a crossing
    into side b, u = b·v/|v| (τ-derivatives of v are time derivatives).
    """
    side = np.full(len(t), float(initial_side))
    for c in crossings:
        side[t >= c.t_c] *= -1.0
    u, u_d1, u_d2 = (np.empty((len(t), 3)) for _ in range(3))
    far = np.ones(len(t), dtype=bool)
    for k, c in enumerate(crossings):
        near = np.abs(t - c.t_c) < c.window
        far &= ~near
        if np.any(near):
            b = initial_side * (-1.0) ** (k + 1)  # the side just after crossing k
            m = normalise_with_rates(*crossing_series(t[near] - c.t_c, c.d))
            u[near], u_d1[near], u_d2[near] = (b * x for x in m)
    n = normalise_with_rates(w[far], w_d1[far], w_d2[far])
    u[far], u_d1[far], u_d2[far] = (side[far, None] * x for x in n)
    return u, u_d1, u_d2
