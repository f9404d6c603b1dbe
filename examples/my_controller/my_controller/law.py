"""The paper's pendulum law (§5.2) with quicker velocity poles.

The law is twokpi's own, core/pendulum_control.PendulumController; only the gains
differ: the velocity time constants τ1, τ2 (|σ1|/g, |σ2|/g) the node gives are
shortened by QUICKER, τ3 (the position correction) is kept. The rest dynamics stay
stable (τ3 > τ1τ2/(τ1 + τ2), docs/design.md), and H follows its reference more
tightly at the price of larger set-points.
"""

from __future__ import annotations

from twokpi.core.pendulum_control import PendulumController

#: Factor on τ1 and τ2 (no unit).
QUICKER = 0.8


class QuickPendulumLaw(PendulumController):
    """Made as every pendulum law is: (l_H in m, g in m/s², (τ1, τ2, τ3) in s)."""

    def __init__(self, l_h: float, g: float, tau):
        tau1, tau2, tau3 = tau
        super().__init__(l_h, g, (QUICKER * tau1, QUICKER * tau2, tau3))
