"""The flat output H of a swing and its time derivatives (paper §4).

H follows the circle of radius r in the x-z plane, H = c + r (f_x, 0, f_z)(t/T) with
f_x = cos α, f_z = sin α. Both are handled at once as f = f_x + i f_z = exp(iα), whose
derivatives follow exactly from f' = iα'f by Leibniz's rule (the chain rule /
Faà di Bruno for cos and sin of α, in recursive form).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .alpha import alpha_derivatives


def f_derivatives(s: np.ndarray, order: int) -> np.ndarray:
    """f = f_x + i f_z = exp(iα(s)) and its s-derivatives up to `order` (§4).

    Returns a complex array of shape (order + 1, *s.shape): real part f_x^(n), imaginary
    part f_z^(n). From f' = iα'f, Leibniz gives f^(n) = Σ_k C(n−1, k) iα^(k+1) f^(n−1−k).
    """
    a = alpha_derivatives(s, order)
    f = np.empty(a.shape, dtype=complex)
    f[0] = np.exp(1j * a[0])
    for n in range(1, order + 1):
        f[n] = sum(math.comb(n - 1, k) * 1j * a[k + 1] * f[n - 1 - k] for k in range(n))
    return f


@functools.lru_cache(maxsize=1)
def crossing_s() -> float:
    """s_c, the root of f̈_x in ]1/2, 1[ (§4): where H can be in free fall.

    f̈_x > 0 near s = 1 (f_x ~ a(1 − s)^5) and f̈_x(1/2) = −α̇²(1/2) < 0, and there is
    a single sign change in between; s_c does not depend on r or g.
    """
    # Bisection rather than scipy's brentq: importing scipy.optimize took half a second
    # of every node's start-up (each controller plans a hold at start), for one root.
    lo, hi = 0.5, 0.99
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi) or hi - lo <= 1e-15:
            return mid
        if f_derivatives(mid, 2)[2].real < 0.0:
            lo = mid
        else:
            hi = mid


def swing_duration(radius: float, g: float) -> float:
    """Duration T of a swing of radius r (§4), derived from χ̈_z(t_c) = −g.

    χ̈_z(t) = (r/T²) f̈_z(t/T), so (r/T²) f̈_z(s_c) = −g gives T = sqrt(−r f̈_z(s_c)/g);
    f̈_z(s_c) = −α̇²(s_c)/sin α(s_c) < 0. (The printed T = sqrt(−g/(r f̈_z)) is garbled:
    it is not even a time.) With r = 0.35 m, g = 9.81 m/s²: T ≈ 1.238 s.
    """
    return math.sqrt(-radius * f_derivatives(crossing_s(), 2)[2].imag / g)


def swing_up_derivatives(t: np.ndarray, radius: float, duration: float, order: int,
                         centre: np.ndarray) -> np.ndarray:
    """H^(n)(t) for n = 0..order on a swing up, shape (order + 1, len(t), 3) (§4).

    χ^(n)(t) = (r/T^n) f^(n)(t/T); H^(0) is offset by the circle centre c.
    """
    f = f_derivatives(np.asarray(t, dtype=float) / duration, order)
    scale = radius / duration ** np.arange(order + 1)
    h = np.zeros(f.shape + (3,))
    h[..., 0] = scale[:, None] * f.real
    h[..., 2] = scale[:, None] * f.imag
    h[0] += centre
    return h
