"""The joint velocity controller node (low level, paper §5).

For each control instant it pairs the velocity set-point with the joint state of the
same measurement stamp (whichever arrives second triggers the computation, so the
result does not depend on delivery order) and publishes τ = τ^r + K(q̇_set − q̇) on
`/joint_efforts` with that stamp. When no set-point is coming (no pendulum
controller, or it went silent for `stale_after`), it holds the arm still at the pose
where it found it, on its own, from the joint states.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from twokpi.core.joint_control import (JointVelocityController, held_reference_effort,
                                       hold_setpoint, velocity_gains)
from twokpi.core.model import load_robot_model
from twokpi.core.nominal_dynamics import NominalDynamics, nominal_inertia_diagonal
from twokpi.nodes.convert import joint_state, seconds_to_ns, stamp_to_ns
from twokpi.nodes.health import Health
from twokpi.nodes.params import require
from twokpi.nodes.reference_track import ReferenceTrack
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.nodes.validation import InputGuard
from twokpi.nodes.qos import LATCHED, STREAM
from twokpi_interfaces.msg import ReferenceTrajectory

#: Joint states kept while waiting for the set-point of the same instant.
BUFFER = 8


class JointControllerNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("joint_controller", context=context,
                         parameter_overrides=parameter_overrides)
        period = require(self, "control_period", float, "s")
        loop_tau = require(self, "loop_time_constant", float, "s (paper: 66 ms)")
        stale = require(self, "stale_after", float, "s")
        if min(period, loop_tau, stale) <= 0.0:
            raise ConfigError("control_period, loop_time_constant and stale_after must be > 0")
        self.control_ns = seconds_to_ns(period)
        self.stale_ns = seconds_to_ns(stale)
        self.model = load_robot_model()
        self.names = list(self.model.joint_names)
        self.actuated = list(self.model.actuated_names)
        self.n_arm = len(self.actuated)
        gains = velocity_gains(nominal_inertia_diagonal(self.model)[: self.n_arm], loop_tau)
        self.law = JointVelocityController(gains, self.model.effort_limit[: self.n_arm])
        self.dynamics = NominalDynamics(self.model)
        self.track = ReferenceTrack(self.model)
        self.states: OrderedDict[int, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self.setpoints: OrderedDict[int, np.ndarray] = OrderedDict()
        self.last_setpoint_ns: int | None = None
        self.last_command_ns = -1
        self.q_hold: np.ndarray | None = None
        self.holding = True
        self.guard_q = InputGuard(self, "/joint_states", self.names, field="position")
        self.guard_qd = InputGuard(self, "/joint_states", self.names, field="velocity")
        self.guard_set = InputGuard(self, "/joint_velocity_setpoint", self.actuated,
                                    field="velocity")
        self.pub = self.create_publisher(JointState, "/joint_efforts", STREAM)
        inputs = [
            self.create_subscription(JointState, "/joint_states", self._on_joint_state, STREAM),
            self.create_subscription(JointState, "/joint_velocity_setpoint", self._on_setpoint,
                                     STREAM)]
        self.health = Health(self, inputs, lambda: {
            "holding": self.holding,
            "rejected": sum(g.rejected_total for g in (self.guard_q, self.guard_qd,
                                                        self.guard_set))})
        self.create_subscription(ReferenceTrajectory, "/reference", self._on_reference,
                                 LATCHED)

    def _on_reference(self, msg: ReferenceTrajectory) -> None:
        try:
            self.track.add(msg)
        except ValueError as err:
            self.get_logger().error(f"rejected /reference: {err}")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_joint_state(self, msg: JointState) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if stamp_ns % self.control_ns:
            return
        q = self.guard_q.check(msg, self._now())
        qd = self.guard_qd.check(msg, self._now()) if q is not None else None
        if q is None or qd is None:
            return
        self.states[stamp_ns] = (q, qd)
        while len(self.states) > BUFFER:
            self.states.popitem(last=False)
        if self._setpoints_stale(stamp_ns):
            self._hold(stamp_ns, q, qd)
        elif stamp_ns in self.setpoints:
            self._follow(stamp_ns)

    def _on_setpoint(self, msg: JointState) -> None:
        qd_set = self.guard_set.check(msg, self._now())
        if qd_set is None:
            return
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self.last_setpoint_ns = max(stamp_ns, self.last_setpoint_ns or stamp_ns)
        if stamp_ns <= self.last_command_ns:
            return  # this instant was already commanded (held while the set-points were stale)
        self.setpoints[stamp_ns] = qd_set
        while len(self.setpoints) > BUFFER:
            self.setpoints.popitem(last=False)
        if stamp_ns in self.states:
            self._follow(stamp_ns)

    def _setpoints_stale(self, stamp_ns: int) -> bool:
        return self.last_setpoint_ns is None or stamp_ns - self.last_setpoint_ns > self.stale_ns

    def _follow(self, stamp_ns: int) -> None:
        q, qd = self.states.pop(stamp_ns)
        qd_set = self.setpoints.pop(stamp_ns)
        if self.holding:
            self.get_logger().info("velocity set-points arriving: following them")
        self.holding = False
        ref, t_rel = self.track.reference_at(stamp_ns)
        effort_ref = held_reference_effort(ref, t_rel, self.control_ns / 1e9)
        self._publish(stamp_ns, self.law.torque(qd[: self.n_arm], qd_set, effort_ref))

    def _hold(self, stamp_ns: int, q: np.ndarray, qd: np.ndarray) -> None:
        if not self.holding or self.q_hold is None:
            self.q_hold = q[: self.n_arm].copy()
            if not self.holding:
                self.get_logger().warning(
                    "no velocity set-point for "
                    f"{(stamp_ns - (self.last_setpoint_ns or 0)) / 1e9:.3f} s: holding the arm")
        self.holding = True
        qd_set = hold_setpoint(q[: self.n_arm], self.q_hold)
        gravity = self.dynamics.gravity_torque(q)[: self.n_arm]
        self.states.pop(stamp_ns, None)
        self._publish(stamp_ns, self.law.torque(qd[: self.n_arm], qd_set, gravity))

    def _publish(self, stamp_ns: int, tau: np.ndarray) -> None:
        self.last_command_ns = stamp_ns
        self.pub.publish(joint_state(self.actuated, stamp_ns, effort=tau))

    def close(self) -> None:
        self.dynamics.close()


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-joint-controller", "joint_controller",
        "Low-level joint velocity loop (paper §5): /joint_states + /joint_velocity_setpoint "
        "+ /reference → /joint_efforts (τ^r + K(q̇_set − q̇)), every control period.", argv)
    return spin_node(lambda ctx: JointControllerNode(context=ctx), rclpy_args)
