"""Bringing a swinging pendulum back to hanging at rest (the plant has no damping).

The §5.2 law on the hanging rest reference recovers swings up to about 1 rad (harness,
pybullet plant: 57° → 6° in 1 s) but loses the pendulum from 1.5 rad on (torques
saturate); one that fell from upright swings through nearly ±π. This law removes
the swing's energy instead, with g, l_H and the measured H, V_H, S, V_S only.

With u = (H − S)/l_H, the swing energy relative to S (per unit mass, zero hanging at
rest) and its rate, from l_H ü = −(S̈ − g)⊥ − l_H |u̇|² u (the pendulum about a moving
S, harness/reduced_model.py), are
    E = ½ |V_H − V_S|² + g l_H (1 + u_z),      dE/dt = −l_H u̇ · S̈.
Moving S with V = k (H − S)_xy, i.e. S̈ = k l_H u̇_xy (S chases the horizontal offset of
H), gives dE/dt = −k l_H² |u̇_xy|² ≤ 0 at any angle and in any swing plane: a small
swing decays at the rate k/2. A slow pull back to the home position (time constant
T_home) keeps S in the workspace and returns it, and |V| is bounded.

Gains from g and l_H alone (ω = √(g/l_H), the small-swing pulsation): k = ω/2 (the
amplitude's time constant is 4/ω = 0.75 s), T_home = 2π/ω (one swing period) and
|V| ≤ ½√(g l_H) (0.93 m/s). On the pybullet plant, a pendulum falling from 5° off
upright with the arm at rest is below 3° of swing after 3.5 s, S stays within 0.25 m of
home and the torques within 2.3 / 6.1 / 0.9 N·m.
"""

from __future__ import annotations

import math

import numpy as np

from twokpi.core.velocity_map import damped_inverse

#: Share of the arm joints' smallest speed limit the damping may ask for (9 rad/s of
#: 15). The damped least-squares inverse that maps V to joint speeds is damped just
#: enough for it (`SwingDamper.jacobian_damping`), at any pose: near the arm's singular
#: poses the lightly damped inverse of the manoeuvres asked for up to 22 rad/s, and a
#: cap on those set-points let them flip every control instant. Half this share (twice
#: the damping) left the arm stuck at a singular pose, unable to damp (docs/faults.md).
SPEED_SHARE = 0.6


class SwingDamper:
    """The Cartesian velocity set-point V of S that damps the swing (see module)."""

    def __init__(self, l_h: float, g: float, joint_speed_limit: float):
        """`joint_speed_limit`: the smallest speed limit of the arm's joints (rad/s)."""
        self.l_h = float(l_h)
        self.g = float(g)
        omega = math.sqrt(self.g / self.l_h)
        self.rate = 0.5 * omega
        self.home_time = 2.0 * math.pi / omega
        self.max_speed = 0.5 * math.sqrt(self.g * self.l_h)
        if joint_speed_limit <= 0.0:
            raise ValueError("the joints' speed limit must be > 0")
        #: d of (JᵀJ + d²I)⁻¹Jᵀ (m): its gain is at most 1/(2d) at any pose, so |V| ≤
        #: max_speed asks at most SPEED_SHARE of the limit of any joint (0.05 m here).
        self.jacobian_damping = self.max_speed / (2.0 * SPEED_SHARE * joint_speed_limit)

    def setpoint(self, h, s, s_home) -> np.ndarray:
        """V (m/s) for the oscillation centre `h`, suspension point `s` and home `s_home`."""
        h, s = np.asarray(h, float), np.asarray(s, float)
        v = -(s - np.asarray(s_home, float)) / self.home_time
        v[:2] += self.rate * (h - s)[:2]
        speed = np.linalg.norm(v)
        return v * (self.max_speed / speed) if speed > self.max_speed else v

    def joint_setpoint(self, jacobian, v) -> np.ndarray:
        """Joint speeds of the arm for V through J = ∂S/∂q_arm, damped least squares:
        within SPEED_SHARE of the limits at any pose, and varying smoothly near a
        singular one. S moves with J J⁺ V, never against V (J J⁺ is positive
        semi-definite), with at least 93 % of V along each of J's directions where J
        is as well conditioned as on the planned manoeuvres (σ ≥ 0.19 m)."""
        return damped_inverse(jacobian, self.jacobian_damping) @ np.asarray(v, float)

    def energy(self, h, v_h, s, v_s) -> float:
        """Swing energy relative to S (m²/s²): zero hanging at rest, 2 g l_H upright."""
        u_z = (np.asarray(h, float) - np.asarray(s, float))[2] / self.l_h
        v_rel = np.asarray(v_h, float) - np.asarray(v_s, float)
        return 0.5 * float(v_rel @ v_rel) + self.g * self.l_h * (1.0 + u_z)

    def amplitude(self, h, v_h, s, v_s) -> float:
        """The angle from hanging (rad) a swing of the same energy would reach."""
        ratio = self.energy(h, v_h, s, v_s) / (self.g * self.l_h)
        return math.acos(max(-1.0, 1.0 - ratio))
