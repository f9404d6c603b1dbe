"""Laws that fail once a manoeuvre moves the arm: for the tests of how the controllers
stop it (tests/integration/test_laws.py). Named as module:Class, the way a user may."""

from __future__ import annotations

import numpy as np
from twokpi.core.joint_control import JointVelocityController
from twokpi.core.pendulum_control import PendulumController, rest_mode


class RaisesWhenTracking(PendulumController):
    """The paper's law until the reference moves: then a division by zero."""

    def update(self, dt, h, v_h, s, ref):
        if rest_mode(ref) == "tracking":
            raise ZeroDivisionError("the user's law divided by zero")
        return super().update(dt, h, v_h, s, ref)


class NanWhenMoving(JointVelocityController):
    """The paper's loop until the plan moves the arm: then torques that are NaN."""

    def torque(self, q_dot, q_dot_set, effort_ref, joints=None, motion=None):
        tau = super().torque(q_dot, q_dot_set, effort_ref, joints, motion)
        if motion is not None and np.any(motion.q_d1):
            return np.full_like(tau, np.nan)
        return tau


class RaisesAfterReset(PendulumController):
    """The paper's law until it is reset (settling after an abort): then it raises."""

    def reset(self) -> None:
        super().reset()
        self.broken = True

    def update(self, dt, h, v_h, s, ref):
        if getattr(self, "broken", False):
            raise RuntimeError("the user's law lost its state")
        return super().update(dt, h, v_h, s, ref)
