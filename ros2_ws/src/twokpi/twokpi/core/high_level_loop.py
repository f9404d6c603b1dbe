"""The high-level loop of paper §5 around the pendulum controller, from joints to joints.

Measured joint angles and velocities → H, V_H, S through the kinematics and l_H →
the §5.2 controller → the Cartesian velocity set-point V of S → joint velocity
set-points through the arm's Jacobian (`velocity_map`). The manipulator model enters
only through its geometry (the Jacobian), as the paper's robustness argument requires.
The §5.2 controller is the pendulum law named `law`, found through the entry-point
group plugins.PENDULUM_LAWS ("paper": pendulum_control.PendulumController) or as
module:Class (docs/extending.md).
"""

from __future__ import annotations

import numpy as np

from twokpi.core import plugins
from twokpi.core.kinematics import jacobian_s, pendulum_state
from twokpi.core.model import RobotModel
from twokpi.core.pendulum_control import PAPER_TAU, PendulumDiagnostics
from twokpi.core.reference import ReferenceSample
from twokpi.core.velocity_map import joint_velocity_setpoint


class PendulumLoop:
    """One instance per pendulum controller.

    `update` runs at every measurement (4 ms): the dynamic feedback's states ξ, ζ are
    integrated at the measurement rate, which tracks 1.7x better than one Euler step
    per 12 ms control period. `joint_setpoint` runs at each control instant.
    """

    def __init__(self, model: RobotModel, tau=PAPER_TAU, measurement_period: float = 0.004,
                 law: str = "paper"):
        self.model = model
        self.n_arm = len(model.actuated_names)
        self.measurement_period = measurement_period
        #: the law, made as Law(l_H, g, (τ1, τ2, τ3)); plugins.LawError if it cannot be
        self.controller = plugins.make(plugins.PENDULUM_LAWS, law, model.l_h, model.g,
                                       tuple(tau))

    def measure(self, q5, qd5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, V_H, S) of a joint state, through the arm's kinematics and l_H."""
        s, _, h, v_h = pendulum_state(self.model, q5, qd5)
        return h, v_h, s

    def update(self, q5, qd5, ref: ReferenceSample) -> tuple[np.ndarray, PendulumDiagnostics]:
        """The Cartesian set-point V of S now, and what the controller saw and decided."""
        h, v_h, s = self.measure(q5, qd5)
        return self.controller.update(self.measurement_period, h, v_h, s, ref)

    def joint_setpoint(self, q5, v_set, ref: ReferenceSample) -> np.ndarray:
        """Joint velocity set-points of the arm realising V (reference speeds fed forward)."""
        q_arm = np.asarray(q5, dtype=float)[: self.n_arm]
        return joint_velocity_setpoint(jacobian_s(self.model, q_arm), v_set,
                                       ref.q_d1[: self.n_arm])
