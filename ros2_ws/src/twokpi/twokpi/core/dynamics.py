"""The nominal rigid-body model of the robot, as the planner and the low-level loop see it.

The manipulator's dynamics enter in four places only: the planner's reference torques
(inverse dynamics along the plan, paper §3-4, from (1)-(3)), the gain of the 66 ms
velocity loop (the inertia each joint sees, §5), the torques that stop and hold the
arm when there is no plan to follow (core/safety.py) and the robust velocity loop's
mass regressor (core/joint_control.py). All four use this interface;
core/ holds no implementation (it would need a physics engine): sim/nominal_dynamics.py
implements it with pybullet on the nominal URDF, and callers pass it in.

Vectors are in model.joint_names order: the 3 arm joints, then the 2 passive Cardan
joints.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .model import RobotModel


class NominalDynamics(Protocol):
    """τ = M(q) q̈ + h(q, q̇) of the nominal robot (masses as in the URDF)."""

    def mass_matrix(self, q5) -> np.ndarray:
        """M(q), (n, n)."""

    def bias_torque(self, q5, qd5) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques h(q, q̇), (n,)."""

    def gravity_torque(self, q5) -> np.ndarray:
        """Torques holding the robot still at q, (n,)."""

    def inverse_dynamics(self, q: np.ndarray, q_d1: np.ndarray,
                         q_d2: np.ndarray) -> np.ndarray:
        """Joint torques for each sample of (N, n) angles, speeds and accelerations."""

    #: the manipulator's links, the columns of mass_regressor
    links: tuple[str, ...]

    def prepare_mass_regressor(self) -> None:
        """Make now what mass_regressor needs (tens of ms), not at its first call."""

    def mass_regressor(self, q5, qd5, qdd5) -> np.ndarray:
        """Y (n, len(links)): τ(s) = τ(1) + Y (s − 1) for links weighing s times the
        nominal (the robust joint velocity loop, core/joint_control.py)."""


def default_dynamics(model: RobotModel) -> NominalDynamics:
    """The simulator's implementation for `model`, for a caller that passes none.

    Imported here, on first use, so that importing core never loads pybullet; the nodes,
    the harness and the CLI obtain it from sim/ themselves.
    """
    from twokpi.sim.nominal_dynamics import nominal_dynamics

    return nominal_dynamics(model)
