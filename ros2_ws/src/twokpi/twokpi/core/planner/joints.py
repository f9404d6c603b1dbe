"""Joint references from the Cartesian reference: IK of S and the Cardan angles (§3-4).

θ = IK(S), θ̇ = J⁻¹ V_S, θ̈ = J⁻¹ (V̇_S − J̇θ̇), and (φ, φ̇, φ̈) from u, u̇, ü and the
arm's motion. Each sample starts from the previous one, so angles stay continuous.
"""

from __future__ import annotations

import numpy as np

from .. import kinematics as kin
from ..model import RobotModel
from .cartesian import CartesianReference
from .validate import PlanError

#: Smallest singular value of dS/dθ allowed (m/rad): below it the arm is near a
#: singularity (stretched, folded or S over the yaw axis) and θ̇ = J⁻¹V_S blows up.
MIN_JACOBIAN_SINGULAR_VALUE = 0.05
#: Smallest cos φ2 allowed: at cos φ2 = 0 the Cardan is in gimbal lock (u on the φ1 axis).
MIN_CARDAN_COS_PHI2 = 0.1


def joint_reference(model: RobotModel, t: np.ndarray,
                    cart: CartesianReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ of the 5 joints (theta1..3, phi1, phi2), shape (N, 5) each (§3-4).

    Raises PlanError if S leaves the arm's reach or comes near a singularity.
    """
    n = len(t)
    q, q_d1, q_d2 = (np.zeros((n, 5)) for _ in range(3))
    q_arm, phi = model.q_rest, np.zeros(2)
    for k in range(n):
        try:
            q_arm = kin.inverse_s(model, cart.s[k], q_guess=q_arm)
        except ValueError as exc:
            raise PlanError(f"S leaves the workspace at t = {t[k]:.3f} s: {exc}") from None
        jac = kin.jacobian_s(model, q_arm)
        sigma = np.linalg.svd(jac, compute_uv=False)[-1]
        if sigma < MIN_JACOBIAN_SINGULAR_VALUE:
            raise PlanError(f"the arm comes near a singularity at t = {t[k]:.3f} s "
                            f"(S = {np.round(cart.s[k], 3).tolist()} m): smallest singular "
                            f"value of dS/dθ {sigma:.3f} m/rad, below "
                            f"{MIN_JACOBIAN_SINGULAR_VALUE} m/rad")
        qd_arm = np.linalg.solve(jac, cart.v_s[k])
        qdd_arm = np.linalg.solve(jac, cart.a_s[k] - kin.jacobian_s_dot_qdot(model, q_arm, qd_arm))
        phi, phi_d1, phi_d2 = kin.cardan_rates(model, q_arm, qd_arm, qdd_arm, cart.u[k],
                                               cart.u_d1[k], cart.u_d2[k], phi_ref=phi)
        if np.cos(phi[1]) < MIN_CARDAN_COS_PHI2:
            raise PlanError(f"the Cardan joint comes near gimbal lock at t = {t[k]:.3f} s "
                            f"(phi2 = {np.degrees(phi[1]):.1f} deg)")
        q[k] = np.concatenate([q_arm, phi])
        q_d1[k] = np.concatenate([qd_arm, phi_d1])
        q_d2[k] = np.concatenate([qdd_arm, phi_d2])
    return q, q_d1, q_d2
