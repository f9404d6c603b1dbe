"""Reference torques: inverse dynamics of the whole robot along the reference (§3-4).

The paper obtains the torques T from the flat output through (1)-(3); here pybullet's
recursive Newton-Euler on the 5-joint URDF does it. The passive Cardan joints must come
out torque-free: that checks H, u, S and the joint derivatives for consistency.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator, Sequence

import numpy as np

from ...sim.quiet_pybullet import import_pybullet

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


class InverseDynamics:
    """A private DIRECT pybullet client holding the URDF with gravity (0, 0, −g)."""

    def __init__(self, urdf_path: str, joint_names: Sequence[str], g: float):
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
        # pybullet wants one entry per movable joint, in URDF order
        self._order = [list(joint_names).index(name) for name in movable]

    def torques(self, q: np.ndarray, q_d1: np.ndarray, q_d2: np.ndarray) -> np.ndarray:
        """Joint torques, shape (N, n_joints) in joint_names order, for each sample (§3).

        Python lists, not numpy arrays, go to pybullet (numpy arrays have crashed it).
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


@functools.lru_cache(maxsize=4)
def inverse_dynamics(urdf_path: str, joint_names: tuple[str, ...], g: float) -> InverseDynamics:
    """One InverseDynamics per URDF and g for the process: loading costs milliseconds."""
    return InverseDynamics(urdf_path, joint_names, g)
