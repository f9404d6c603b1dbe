"""Joint velocity set-points from the Cartesian set-point V of S (paper §5: the
high-level output, "after a transformation into angular velocity, the velocity
set-point of the low-level").

q̇_set = q̇^r + J⁺(V − J q̇^r), J = ∂S/∂q_arm at the measured angles and J⁺ its damped
least-squares inverse (JᵀJ + d²I)⁻¹Jᵀ. Where J is well conditioned this is J⁻¹V up to
(d/σ_min)² of the correction (σ_min ≥ 0.19 m along the planned manoeuvres: 0.3 %), so
J q̇_set ≈ V; near a singular configuration only the correction V − J q̇^r is damped,
not the planned motion q̇^r, which the planner keeps feasible.
"""

from __future__ import annotations

import numpy as np

#: Damping d of the least-squares inverse (m): far below the smallest singular value of
#: J on the planned manoeuvres (0.19 m), so it only acts near a singularity.
JACOBIAN_DAMPING = 0.01


def damped_inverse(jacobian, damping: float = JACOBIAN_DAMPING) -> np.ndarray:
    """(JᵀJ + d²I)⁻¹Jᵀ."""
    j = np.asarray(jacobian, float)
    return np.linalg.solve(j.T @ j + damping**2 * np.eye(j.shape[1]), j.T)


def joint_velocity_setpoint(jacobian, v_set, q_dot_ref, damping: float = JACOBIAN_DAMPING):
    """q̇_set = q̇^r + J⁺(V − J q̇^r) for the actuated joints."""
    j = np.asarray(jacobian, float)
    q_dot_ref = np.asarray(q_dot_ref, float)
    return q_dot_ref + damped_inverse(j, damping) @ (np.asarray(v_set, float) - j @ q_dot_ref)
