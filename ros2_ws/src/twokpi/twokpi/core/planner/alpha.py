"""The angle profile α(s) of the circular swing (paper §4).

α is the unique polynomial of degree 9 with α(0) = −π/2, α(1) = π/2 and its
derivatives of orders 1 to 4 zero at both ends (10 conditions, 10 coefficients):
α(s) = −π/2 + π·P(s), P(s) = 126 s⁵ − 420 s⁶ + 540 s⁷ − 315 s⁸ + 70 s⁹. It is
symmetric, α(1 − s) = −α(s) (P(1 − s) = 1 − P(s)), and strictly increasing on ]0, 1[.
The paper's Fig. 2 caption says "degree 8", but no polynomial of degree 8 meets the 10
conditions; degree 9 is the one that reproduces the stated s_c ≈ 0.630, T ≈ 1.238 s.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

#: Coefficients of P in increasing powers of s.
P_COEFFS = np.array([0.0, 0, 0, 0, 0, 126, -420, 540, -315, 70])


def alpha_derivatives(s: np.ndarray, order: int) -> np.ndarray:
    """α and its s-derivatives up to `order` at `s`, shape (order + 1, *s.shape) (§4).

    Exact polynomial derivatives (zero beyond order 9). For s > 1/2 the symmetry
    α(s) = −α(1 − s) is used, so that both ends are evaluated near a root of P's
    expansion: the boundary conditions then hold to round-off, not to the ~1e-10 that
    the cancellation of P's large coefficients near s = 1 would leave.
    """
    s = np.asarray(s, dtype=float)
    upper = s > 0.5
    x = np.where(upper, 1.0 - s, s)
    out = np.zeros((order + 1,) + s.shape)
    coeffs = P_COEFFS
    for n in range(min(order, P_COEFFS.size - 1) + 1):
        out[n] = np.pi * npoly.polyval(x, coeffs)
        coeffs = npoly.polyder(coeffs)
    out[0] -= np.pi / 2.0
    # α^(n)(s) = (−1)^(n+1) α^(n)(1 − s) on the upper half
    sign = (-1.0) ** np.arange(1, order + 2)
    return np.where(upper, sign.reshape((-1,) + (1,) * s.ndim) * out, out)
