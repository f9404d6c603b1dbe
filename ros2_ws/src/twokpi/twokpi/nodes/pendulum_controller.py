"""The pendulum (high-level) controller node, paper §5.2.

At every measurement it advances the dynamic feedback (ξ, ζ); at every control instant
(a measurement stamp on the control grid) it turns the measured joint state and the
reference in force into joint velocity set-points of the arm, published with that
measurement's stamp, and publishes what it saw and decided on `/pendulum_state`. It runs all the time: holding the hanging pendulum before a
manoeuvre, tracking during it, balancing upright after a swing-up.
"""

from __future__ import annotations

from geometry_msgs.msg import Vector3
from rclpy.node import Node
from sensor_msgs.msg import JointState

from twokpi.core.model import load_robot_model
from twokpi.core.pendulum_loop import PendulumLoop
from twokpi.nodes.convert import joint_state, ns_to_stamp, seconds_to_ns, stamp_to_ns
from twokpi.nodes.health import Health
from twokpi.nodes.params import require
from twokpi.nodes.reference_track import ReferenceTrack
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.nodes.validation import InputGuard
from twokpi.nodes.qos import LATCHED, STREAM
from twokpi_interfaces.msg import PendulumState, ReferenceTrajectory



def vector3(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class PendulumControllerNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("pendulum_controller", context=context,
                         parameter_overrides=parameter_overrides)
        period = require(self, "control_period", float, "s")
        tau = [require(self, f"tau{i}", float, f"|sigma{i}|/g (s)") for i in (1, 2, 3)]
        if min(tau) <= 0.0 or period <= 0.0:
            raise ConfigError("tau1..3 and control_period must be > 0")
        self.control_ns = seconds_to_ns(period)
        self.model = load_robot_model()
        self.loop = PendulumLoop(self.model, tau=tau,
                                 measurement_period=self.model.measurement_period)
        self.track = ReferenceTrack(self.model)
        self.names = list(self.model.joint_names)
        self.actuated = list(self.model.actuated_names)
        self.guard_q = InputGuard(self, "/joint_states", self.names, field="position")
        self.guard_qd = InputGuard(self, "/joint_states", self.names, field="velocity")
        self.steps = 0
        self.pub_setpoint = self.create_publisher(JointState, "/joint_velocity_setpoint",
                                                  STREAM)
        self.pub_state = self.create_publisher(PendulumState, "/pendulum_state", STREAM)
        sub = self.create_subscription(JointState, "/joint_states", self._on_joint_state, STREAM)
        self.health = Health(self, [sub], lambda: {
            "control_steps": self.steps, "maneuver": self.track.maneuver,
            "rejected": self.guard_q.rejected_total + self.guard_qd.rejected_total})
        self.create_subscription(ReferenceTrajectory, "/reference", self._on_reference,
                                 LATCHED)

    def _on_reference(self, msg: ReferenceTrajectory) -> None:
        try:
            self.track.add(msg)
        except ValueError as err:
            self.get_logger().error(f"rejected /reference: {err}")

    def _on_joint_state(self, msg: JointState) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        now_ns = self.get_clock().now().nanoseconds
        q = self.guard_q.check(msg, now_ns)
        qd = self.guard_qd.check(msg, now_ns) if q is not None else None
        if q is None or qd is None:
            return
        ref, t_rel = self.track.at(stamp_ns)
        v_set, diag = self.loop.update(q, qd, ref)
        if stamp_ns % self.control_ns:
            return
        qd_set = self.loop.joint_setpoint(q, v_set, ref)
        self.steps += 1
        self.pub_setpoint.publish(joint_state(self.actuated, stamp_ns, velocity=qd_set))
        self.pub_state.publish(self._state_msg(stamp_ns, t_rel, ref, diag))

    def _state_msg(self, stamp_ns, t_rel, ref, diag) -> PendulumState:
        msg = PendulumState()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.mode = diag.mode
        msg.maneuver = self.track.maneuver
        msg.t_rel = float(t_rel)
        msg.h, msg.v_h, msg.u, msg.s = (vector3(x) for x in (diag.h, diag.v_h, diag.u, diag.s))
        msg.h_ref, msg.v_h_ref, msg.u_ref = (vector3(x) for x in (ref.h, ref.h_d1, ref.u))
        msg.s_r_dot = float(diag.s_r_dot)
        msg.position_error = vector3(diag.position_error)
        msg.velocity_error = vector3(diag.velocity_error)
        msg.angle_error = float(diag.angle_error)
        msg.angle_from_up = float(diag.angle_from_up)
        msg.xi = float(diag.xi)
        msg.zeta = float(diag.zeta)
        msg.v_setpoint = vector3(diag.v_setpoint)
        return msg


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-pendulum-controller", "pendulum_controller",
        "High-level pendulum controller (paper §5.2): /joint_states + /reference → "
        "/joint_velocity_setpoint and /pendulum_state, every control period.", argv)
    return spin_node(lambda ctx: PendulumControllerNode(context=ctx), rclpy_args)
