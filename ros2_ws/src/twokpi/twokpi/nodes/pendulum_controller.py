"""The pendulum (high-level) controller node, paper §5.2, and the manoeuvre's supervisor.

At every measurement it advances the dynamic feedback (ξ, ζ); at every control instant
(a measurement stamp on the control grid) it turns the measured joint state and the
reference in force into joint velocity set-points of the arm, published with that
measurement's stamp, and publishes what it saw and decided on `/pendulum_state` (built
only while someone subscribes: the swing client, the recorder, plots). It
runs all the time: holding the hanging pendulum before a manoeuvre, tracking during
it, balancing upright after a swing-up.

Faults (core/safety.ManeuverSupervisor, judged on measurement stamps):
- a pendulum beyond recovery (u more than `abort_angle` from u^r while it is held
  upright), an emergency stop (latched /emergency_stop/active) or a drive fault (latched
  /drive/fault/active: the simulator's drive braked the arm) aborts the manoeuvre:
  mode "aborted", diagnostics ERROR; the plan is abandoned and zero set-points bring
  the arm to rest;
- once the arm is at rest and no emergency stop or drive fault is active, "damping"
  (core/damping.SwingDamper: S moved against the swing, from g, l_H and the measured
  state, its joint set-points within 60 % of the joints' speed limits at any pose) takes the
  swing's energy out, "settling" runs the §5.2 law on the hanging rest
  until H is back at rest, and the controller is idle ("idle_down"), ready for a plan;
- joint states stamped more than `stale_after` after the previous ones (the derivator
  died and came back) abort the manoeuvre too (the joint controller stopped the arm
  meanwhile) and restart ξ, ζ; while none come, the mode is "stale_input"
  (diagnostics WARN: the joint controller, which stops the arm, reports the fault).
- the pendulum law (parameter `law`, a plug-in: core/plugins.py, docs/extending.md)
  raising or returning a set-point that is not finite is a bad input of a kind: the
  manoeuvre is aborted and the arm brought to rest, the law named on /diagnostics and
  in the log; it is not run again (latched, as a drive fault is).
The mode is published when it changes on /pendulum_controller/mode (std_msgs/String,
latched): the planner refuses plans while the pendulum recovers and knows it hangs
after an abort; the joint controller drops the aborted plan's reference torques.
/joint_states is checked and taken from the derivator only (nodes/validation.py); it
and the set-points travel as CDR bytes read and written in place (nodes/streams.py).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from twokpi_interfaces.msg import PendulumState, ReferenceTrajectory

from twokpi.core.damping import SwingDamper
from twokpi.core.high_level_loop import PendulumLoop
from twokpi.core.kinematics import jacobian_s
from twokpi.core.model import load_robot_model
from twokpi.core.pendulum_control import UP, PendulumDiagnostics
from twokpi.core.plugins import LawError, run_law
from twokpi.core.reference_track import ReferenceTrack
from twokpi.core.safety import ABORTED, DAMPING, SETTLING, STALE_INPUT, ManeuverSupervisor
from twokpi.core.tf_tree import WORLD
from twokpi.nodes.convert import NS, ns_to_stamp, seconds_to_ns
from twokpi.nodes.health import ERROR, OK, WARN, Health
from twokpi.nodes.param_schema import PENDULUM_CONTROLLER
from twokpi.nodes.params import check_multiple, declare
from twokpi.nodes.qos import CHAIN_INPUT, EVENTS, LATCHED, STREAM
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.nodes.streams import joint_arrays, joint_wire, raw_input
from twokpi.nodes.validation import InputGuard, check_joint_state, check_reference


def vector3(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _angle(a, b) -> float:
    return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))


class PendulumControllerNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("pendulum_controller", context=context,
                         parameter_overrides=parameter_overrides)
        p = declare(self, PENDULUM_CONTROLLER)
        period, stale = p["control_period"], p["stale_after"]
        tau = [p[f"tau{i}"] for i in (1, 2, 3)]
        self.supervisor = ManeuverSupervisor(p["abort_angle"])  # its range is within (0, π)
        self.model = load_robot_model()
        check_multiple(self, "control_period", period, "robot's measurement period",
                       self.model.measurement_period)
        self.control_ns = seconds_to_ns(period)
        self.stale_ns = seconds_to_ns(stale)
        try:
            self.loop = PendulumLoop(self.model, tau=tau, law=p["law"],
                                     measurement_period=self.model.measurement_period)
        except LawError as err:
            raise ConfigError(f"parameter 'law' of node '{self.get_name()}': {err}") from None
        self.law_name = p["law"]
        self.law_fault = ""  # why the law failed, if it did (it is not run again)
        self.track = ReferenceTrack(self.model)
        self.rest = self.track.rest.sample(0.0)
        self.names = list(self.model.joint_names)
        self.actuated = list(self.model.actuated_names)
        self.n_arm = len(self.actuated)
        self.damper = SwingDamper(self.model.l_h, self.model.g,
                                  float(min(self.model.velocity_limit[: self.n_arm])))
        self.guard_states = InputGuard(
            self, "/joint_states", lambda m, now: check_joint_state(m, self.names, now))
        self.guard_reference = InputGuard(
            self, "/reference", lambda m, now: check_reference(m, self.model, now))
        self.steps = 0
        self.last_stamp_ns: int | None = None
        self.input_lost = ""  # why the joint states were interrupted, until judged
        self.emergency_stop = False
        self.drive_fault = False
        self.mode = ""
        self.pub_setpoint = self.create_publisher(JointState, "/joint_velocity_setpoint",
                                                  STREAM)
        self.pub_state = self.create_publisher(PendulumState, "/pendulum_state", STREAM)
        self.out_setpoint = joint_wire("/joint_velocity_setpoint", self.model)
        self.pub_mode = self.create_publisher(String, "/pendulum_controller/mode", EVENTS)
        self.input_states = raw_input(
            self, JointState, "/joint_states", self.guard_states,
            joint_arrays(joint_wire("/joint_states", self.model)), self._on_joint_state,
            CHAIN_INPUT)
        self.create_subscription(ReferenceTrajectory, "/reference", self._on_reference,
                                 LATCHED)
        self.create_subscription(Bool, "/emergency_stop/active", self._on_emergency_stop,
                                 LATCHED)
        self.create_subscription(Bool, "/drive/fault/active", self._on_drive_fault, LATCHED)
        guards = (self.guard_states, self.guard_reference)
        self.health = Health(self, [self.input_states.sub], lambda: {
            "control_steps": self.steps, "maneuver": self.track.maneuver, "mode": self.mode,
            "rejected": sum(g.rejected_total for g in guards)}, guards,
            (self.input_states.senders,))
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.1, self._check_stale, clock=wall)

    def _on_reference(self, msg: ReferenceTrajectory) -> None:
        checked = self.guard_reference.check(msg, self.get_clock().now().nanoseconds)
        if checked is not None:
            self.track.add(*checked)

    def _on_emergency_stop(self, msg: Bool) -> None:
        self.emergency_stop = bool(msg.data)

    def _on_drive_fault(self, msg: Bool) -> None:
        self.drive_fault = bool(msg.data)

    def _check_stale(self) -> None:
        """No joint state for `stale_after` of sim time: say so (nothing else to do)."""
        now_ns = self.get_clock().now().nanoseconds
        if self.last_stamp_ns is not None and now_ns - self.last_stamp_ns > self.stale_ns:
            self._set_mode(STALE_INPUT)

    def _on_joint_state(self, data: bytes) -> None:
        taken = self.input_states.take(data, self.get_clock().now().nanoseconds)
        if taken is None:
            return
        stamp_ns, (q, qd) = taken
        if self.last_stamp_ns is not None and stamp_ns - self.last_stamp_ns > self.stale_ns:
            self.input_lost = (f"no joint states for "
                               f"{(stamp_ns - self.last_stamp_ns) / NS:.3f} s")
            self.loop.controller.reset()
        self.last_stamp_ns = stamp_ns
        diag = None
        if self.supervisor.following:
            ref, t_rel = self.track.at(stamp_ns)
            v_set, diag = self._law(q, qd, ref)
        if stamp_ns % self.control_ns:
            return
        h, v_h, s = (diag.h, diag.v_h, diag.s) if diag else self.loop.measure(q, qd)
        jacobian = jacobian_s(self.model, q[: self.n_arm])
        v_s = jacobian @ qd[: self.n_arm]
        changed = self.supervisor.step(
            t=stamp_ns / NS, emergency_stop=self.emergency_stop, drive_fault=self.drive_fault,
            angle_error=diag.angle_error if diag else 0.0,
            upright=diag is not None and diag.mode == "idle_up",
            hanging_idle=diag is not None and diag.mode == "idle_down",
            amplitude=self.damper.amplitude(h, v_h, s, v_s),
            position_error=float(np.linalg.norm(h - self.rest.h)),
            s_speed=float(np.linalg.norm(v_s)), input_lost=self.input_lost,
            law_fault=self.law_fault)
        self.input_lost = ""
        mode = self.supervisor.mode
        if changed and mode == ABORTED:
            self.track.abandon()
        if changed and mode in (ABORTED, SETTLING):
            self.loop.controller.reset()
        if self.supervisor.following and diag is None:
            # into settling: the first step of a fresh dynamic feedback
            ref, t_rel = self.track.at(stamp_ns)
            v_set, diag = self._law(q, qd, ref)
        if diag is None:  # no law at this instant (or it has just failed: aborted at the next)
            ref, t_rel = self.rest, 0.0
            v_set = (np.zeros(3) if mode == ABORTED
                     else self.damper.setpoint(h, s, self.rest.s))
            diag = self._measured(mode, h, v_h, s, v_set)
        qd_set = (self.damper.joint_setpoint(jacobian, v_set) if mode == DAMPING
                  else self.loop.joint_setpoint(q, v_set, ref))
        self.steps += 1
        self._set_mode(diag.mode if mode == "normal" else mode)
        self.pub_setpoint.publish(self.out_setpoint.write(stamp_ns, velocity=qd_set))
        if self.pub_state.get_subscription_count():  # tools only: not built for no one
            self.pub_state.publish(self._state_msg(stamp_ns, t_rel, ref, diag))

    def _law(self, q, qd, ref):
        """(V, diagnostics) of the law at this measurement; (None, None) once it failed."""
        if not self.law_fault:
            out, why = run_law(lambda: self.loop.update(q, qd, ref), output=lambda r: r[0])
            if not why:
                return out
            self.law_fault = f"pendulum law {self.law_name!r} {why}"
            self.get_logger().error(f"{self.law_fault}: manoeuvre aborted, arm stopped")
        return None, None

    def _measured(self, mode: str, h, v_h, s, v_set) -> PendulumDiagnostics:
        """What the controller sees while it does not run the §5.2 law (hanging rest)."""
        u = (h - s) / np.linalg.norm(h - s)
        ctrl = self.loop.controller
        return PendulumDiagnostics(
            t=0.0, mode=mode, h=h, v_h=v_h, u=u, s=s, position_error=h - self.rest.h,
            velocity_error=v_h - self.rest.h_d1, angle_error=_angle(u, self.rest.u),
            angle_from_up=_angle(u, UP), xi=ctrl.xi, zeta=ctrl.zeta or 0.0,
            s_r_dot=self.rest.s_r_dot, v_setpoint=v_set)

    def _set_mode(self, mode: str) -> None:
        if mode == self.mode:
            return
        self.mode = mode
        self.pub_mode.publish(String(data=mode))
        if mode == STALE_INPUT:
            self.health.set(WARN, f"no joint states for more than {self.stale_ns / NS:g} s")
        elif mode == ABORTED:
            self.health.set(ERROR, f"manoeuvre aborted: {self.supervisor.reason}")
        elif mode == DAMPING:
            self.health.set(WARN, "damping the pendulum's swing after an abort")
        elif mode == SETTLING:
            self.health.set(WARN, "bringing the pendulum to rest, hanging")
        else:
            self.health.set(OK, mode)

    def _state_msg(self, stamp_ns, t_rel, ref, diag) -> PendulumState:
        msg = PendulumState()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.header.frame_id = WORLD  # the frame of h, v_h, u, s and the errors
        msg.mode = self.mode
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
        "/joint_velocity_setpoint and /pendulum_state, every control period; aborts a "
        "manoeuvre the pendulum cannot follow and brings it back to hanging at rest.", argv)
    return spin_node(lambda ctx: PendulumControllerNode(context=ctx), rclpy_args)
