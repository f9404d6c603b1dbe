"""The nominal rigid-body model (core/dynamics.NominalDynamics) on pybullet.

One private DIRECT client per process holds the nominal URDF with gravity (0, 0, −g):
the plant may have scaled masses, this never does. The planner, the joint controller
and the harness share it (`nominal_dynamics(model)`); loading costs milliseconds and
the client lives as long as the process. pybullet wants python lists (numpy arrays have
crashed it), one entry per movable joint in URDF order, including the two passive
Cardan joints.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator, Sequence

import numpy as np

from twokpi.core.model import RobotModel

from .quiet_pybullet import import_pybullet

# without its build-time line on stderr, which would break the CLI's one-line errors
pybullet = import_pybullet()


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C-level stdout: pybullet's URDF warnings would corrupt `--json` output."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
            ctypes.CDLL(None).fflush(None)  # C's buffered output goes while still silenced
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class PybulletDynamics:
    """M(q), h(q, q̇), inverse dynamics and the mass regressor of the URDF's links
    `links` (the manipulator's), in joint_names order."""

    def __init__(self, urdf_path: str, joint_names: Sequence[str], g: float,
                 links: Sequence[str] = ()):
        self.urdf_path = urdf_path
        self.links = tuple(links)
        self._doubled: list[int] | None = None  # bodies of mass_regressor (prepare_...)
        self._cid = pybullet.connect(pybullet.DIRECT)
        pybullet.setGravity(0.0, 0.0, -g, physicsClientId=self._cid)
        with _quiet_stdout():
            self._body = pybullet.loadURDF(urdf_path, useFixedBase=True,
                                           flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                           physicsClientId=self._cid)
        movable = [info[1].decode() for info in
                   (pybullet.getJointInfo(self._body, j, physicsClientId=self._cid)
                    for j in range(pybullet.getNumJoints(self._body, physicsClientId=self._cid)))
                   if info[2] != pybullet.JOINT_FIXED]
        missing = set(joint_names) - set(movable)
        if missing or len(movable) != len(joint_names):
            raise ValueError(f"URDF movable joints {movable} do not match {list(joint_names)}")
        # position k of a pybullet vector holds joint joint_names[self._order[k]]
        self._order = [list(joint_names).index(name) for name in movable]
        self._link_index = {
            pybullet.getJointInfo(self._body, j, physicsClientId=self._cid)[12].decode(): j
            for j in range(pybullet.getNumJoints(self._body, physicsClientId=self._cid))}

    def _lists(self, *vectors):
        return [np.asarray(v, float)[self._order].tolist() for v in vectors]

    def mass_matrix(self, q5) -> np.ndarray:
        """M(q), (n, n), rows and columns in joint_names order."""
        (q,) = self._lists(q5)
        m = np.array(pybullet.calculateMassMatrix(self._body, q, physicsClientId=self._cid))
        out = np.empty_like(m)
        out[np.ix_(self._order, self._order)] = m
        return out

    def gravity_torque(self, q5) -> np.ndarray:
        """Torques holding the robot still at q5 (n,): inverse dynamics at rest."""
        return self.bias_torque(q5, np.zeros(len(q5)))

    def bias_torque(self, q5, qd5) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques h(q, q̇) (n,): inverse dynamics at
        zero acceleration, so that τ = M(q) q̈ + h(q, q̇)."""
        q, qd, zero = self._lists(q5, qd5, np.zeros(len(q5)))
        tau = pybullet.calculateInverseDynamics(self._body, q, qd, zero,
                                                physicsClientId=self._cid)
        out = np.empty(len(tau))
        out[self._order] = tau
        return out

    def inverse_dynamics(self, q: np.ndarray, q_d1: np.ndarray, q_d2: np.ndarray) -> np.ndarray:
        """Joint torques, shape (N, n) in joint_names order, for each sample (§3).

        A sample equal to the one before (a hold at rest) reuses its torques.
        """
        state = np.hstack([q[:, self._order], q_d1[:, self._order], q_d2[:, self._order]])
        new = np.ones(len(state), dtype=bool)
        new[1:] = np.any(state[1:] != state[:-1], axis=1)
        n = len(self._order)
        tau = np.array([pybullet.calculateInverseDynamics(
            self._body, row[:n].tolist(), row[n:2 * n].tolist(), row[2 * n:].tolist(),
            physicsClientId=self._cid) for row in state[new]])
        out = np.empty_like(q)
        out[:, self._order] = tau[np.cumsum(new) - 1]
        return out


    def prepare_mass_regressor(self) -> None:
        """Load what mass_regressor needs, one model per link with that link's mass
        doubled: 20 to 40 ms here, up to the drive's command timeout, so a control
        loop does it at start-up, not at the first instant that needs the regressor."""
        if self._doubled is not None:
            return
        self._doubled = []
        for name in self.links:
            with _quiet_stdout():
                body = pybullet.loadURDF(self.urdf_path, useFixedBase=True,
                                         flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                         physicsClientId=self._cid)
            link = self._link_index[name]
            mass = pybullet.getDynamicsInfo(body, link, physicsClientId=self._cid)[0]
            pybullet.changeDynamics(body, link, mass=2.0 * mass, physicsClientId=self._cid)
            self._doubled.append(body)

    def mass_regressor(self, q5, qd5, qdd5) -> np.ndarray:
        """Y (n, len(links)), column l: the inverse-dynamics torques per unit of relative
        error of link l's mass (its centre of mass and inertia kept), so that a robot
        whose links weigh s_l times the nominal needs τ(s) = τ(1) + Y (s − 1).

        The Newton-Euler torques are linear in each link's mass (m_l J_l^T (a_l − g) plus
        the inertia terms, which do not depend on it): the column is the torque of a
        model with that link's mass doubled minus the nominal one, both at (q, q̇, q̈).
        """
        self.prepare_mass_regressor()
        q, qd, qdd = self._lists(q5, qd5, qdd5)
        nominal = np.array(pybullet.calculateInverseDynamics(self._body, q, qd, qdd,
                                                             physicsClientId=self._cid))
        out = np.empty((len(nominal), len(self._doubled)))
        for col, body in enumerate(self._doubled):
            out[self._order, col] = np.array(pybullet.calculateInverseDynamics(
                body, q, qd, qdd, physicsClientId=self._cid)) - nominal
        return out


@functools.cache
def _load(urdf_path: str, joint_names: tuple[str, ...], g: float,
          links: tuple[str, ...]) -> PybulletDynamics:
    return PybulletDynamics(urdf_path, joint_names, g, links)


def nominal_dynamics(model: RobotModel) -> PybulletDynamics:
    """The process's one nominal model of `model`'s URDF and g (loaded on first use)."""
    return _load(str(model.urdf_path), tuple(model.joint_names), float(model.g),
                 tuple(model.manipulator_links))


def nominal_inertia_diagonal(model: RobotModel, q5=None) -> np.ndarray:
    """Diagonal of the nominal mass matrix at q5 (default: q_rest, hanging), all joints."""
    q5 = np.concatenate([model.q_rest, [0.0, 0.0]]) if q5 is None else q5
    return np.diag(nominal_dynamics(model).mass_matrix(q5)).copy()
