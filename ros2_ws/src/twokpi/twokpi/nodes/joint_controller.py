"""The joint velocity controller node (low level, paper §5), and the arm's safety.

Following: for each control instant it publishes τ = τ^r + K(q̇_set − q̇) on
`/joint_efforts` with that instant's stamp, from the velocity set-point and the joint
state of the same measurement stamp. Which instant is answered when, with what, and
whether the arm follows or is stopped, is core/control_instants.ControlInstants: in
realtime (parameter `mode`, set by twokpi-graph --mode) every instant is answered by
its deadline, the next measurement, with the stop ramp if the set-point is stale; in
lockstep the inputs of an instant are waited for (up to `answer_timeout` wall seconds).

Stopping (core/safety.SafeStop): whenever following is not safe (no input yet, an input
stale for more than `stale_after`, emergency stop, drive fault), the arm is brought to
rest within its limits, each joint decelerated at `stop_deceleration` (harder near a
position limit) and then held where it stopped, with the nominal model's torques for
that motion whatever the pendulum does (core/safety.held_arm_torque) plus the same
velocity loop (the paper's, its gains capped at the measured pose where they would
diverge, core/joint_control.capped_gains; a robust loop's state is reset). It
follows again as soon as its inputs are fresh (after an emergency stop or a drive
fault, once /reset was called). The state and the reason are on /diagnostics and in
the log.

Services /emergency_stop and /reset (std_srvs/Trigger): served here because this is
the last node before the motors, so a stop depends on no other node. The state is
published latched on /emergency_stop/active (std_msgs/Bool): the planner refuses new
plans meanwhile, the pendulum controller aborts its manoeuvre. The drive's fault
(latched /drive/fault/active from the simulator) stops the arm the same way; /reset
also asks the drive to release (/drive/reset_request, std_msgs/String), which it does
once this node's commands reach it again (a topic, not the drive's /drive/reset
service: a service callback here must not wait for another node's answer).

Inputs are checked (nodes/validation.py), each periodic one taken from its sender only
(a second publisher's messages are rejected as "foreign"); the periodic streams travel
as CDR bytes read and written in place (nodes/streams.py). A set-point off the control
grid is rejected too ("grid"); one for an instant already answered is not needed.
The plan's reference torques come from /reference; a manoeuvre the pendulum
controller aborted (latched /pendulum_controller/mode) is abandoned here too, and while
it recovers (aborted, damping) the velocity loop runs as the paper's, state reset, as
during a stop: the fault behaviour is the same whichever `velocity_loop` runs.

The velocity loop is a plug-in (core/plugins.py, docs/extending.md): a name that is
not one is a one-line error at start-up; a loop that raises or returns torques that are
not finite is treated as a bad input: the arm is stopped, with the loop named on
/diagnostics and in the log (core/control_instants.ControlInstants.law_failed), and it
is not run again. Stopping and recovering always run the paper's loop.
"""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger
from twokpi_interfaces.msg import EncoderState, ReferenceTrajectory

from twokpi.core.control_instants import WARN as CORE_WARN
from twokpi.core.control_instants import Answer, ControlInstants
from twokpi.core.joint_control import (
    JointVelocityController,
    held_reference_sample,
    make_velocity_loop,
    velocity_gains,
)
from twokpi.core.model import load_robot_model
from twokpi.core.plugins import LawError, law_diagnostics, run_law
from twokpi.core.reference_track import ReferenceTrack
from twokpi.core.safety import ABORTED, DAMPING, CountFallback, SafeStop, held_arm_torque
from twokpi.nodes.convert import NS, seconds_to_ns, stamp_to_ns
from twokpi.nodes.health import ERROR, OK, WARN, Health
from twokpi.nodes.param_schema import JOINT_CONTROLLER
from twokpi.nodes.params import check_multiple, declare
from twokpi.nodes.qos import CHAIN_INPUT, EVENTS, LATCHED, STREAM
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.nodes.streams import encoder_arrays, encoder_wire, joint_arrays, joint_wire, raw_input
from twokpi.nodes.validation import (
    InputGuard,
    check_encoders,
    check_joint_array,
    check_joint_state,
    check_reference,
)
from twokpi.sim.nominal_dynamics import nominal_dynamics, nominal_inertia_diagonal


class JointControllerNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("joint_controller", context=context,
                         parameter_overrides=parameter_overrides)
        p = declare(self, JOINT_CONTROLLER)
        period, loop_tau, stale = p["control_period"], p["loop_time_constant"], p["stale_after"]
        velocity_loop, deceleration = p["velocity_loop"], p["stop_deceleration"]
        self.model = load_robot_model()
        check_multiple(self, "control_period", period, "robot's measurement period",
                       self.model.measurement_period)
        self.control_ns = seconds_to_ns(period)
        stale_ns = seconds_to_ns(stale)
        self.names = list(self.model.joint_names)
        self.actuated = list(self.model.actuated_names)
        self.n_arm = len(self.actuated)
        gains = velocity_gains(nominal_inertia_diagonal(self.model)[: self.n_arm], loop_tau)
        self.dynamics = nominal_dynamics(self.model)
        limits = self.model.effort_limit[: self.n_arm]
        try:
            self.law = make_velocity_loop(velocity_loop, gains, limits, period, self.dynamics)
        except LawError as err:
            raise ConfigError(f"parameter 'velocity_loop' of node '{self.get_name()}': "
                              f"{err}") from None
        self.law_name = velocity_loop
        # stops, recoveries: capped at the measured pose, where those can take the arm
        self.safe_loop = JointVelocityController(gains, limits, period, self.dynamics)
        self.recovering = False  # the pendulum controller's mode is aborted or damping
        self.track = ReferenceTrack(self.model, dynamics=self.dynamics)
        stop = SafeStop(deceleration, self.model.position_lower[: self.n_arm],
                        self.model.position_upper[: self.n_arm])
        self.instants = ControlInstants(
            self.control_ns, stale_ns, stop,
            CountFallback(self.model.encoder_resolution, self.control_ns),
            realtime=p["mode"] == "realtime", answer_timeout=p["answer_timeout"])
        self.commands = 0

        self.guard_states = InputGuard(
            self, "/joint_states", lambda m, now: check_joint_state(m, self.names, now))
        self.guard_setpoints = InputGuard(self, "/joint_velocity_setpoint",
                                          self._check_setpoint)
        self.guard_encoders = InputGuard(
            self, "/encoders",
            lambda m, now: check_encoders(m, self.names, self.model.encoder_resolution, now))
        self.guard_reference = InputGuard(
            self, "/reference", lambda m, now: check_reference(m, self.model, now))
        self.pub = self.create_publisher(JointState, "/joint_efforts", STREAM)
        self.out = joint_wire("/joint_efforts", self.model)
        self.pub_stop = self.create_publisher(Bool, "/emergency_stop/active", LATCHED)
        self.pub_stop.publish(Bool(data=False))
        self.input_states = raw_input(
            self, JointState, "/joint_states", self.guard_states,
            joint_arrays(joint_wire("/joint_states", self.model)), self._on_joint_state,
            CHAIN_INPUT)
        self.input_setpoints = raw_input(
            self, JointState, "/joint_velocity_setpoint", self.guard_setpoints,
            joint_arrays(joint_wire("/joint_velocity_setpoint", self.model),
                         grid_ns=self.control_ns), self._on_setpoint, STREAM)
        self.input_encoders = raw_input(
            self, EncoderState, "/encoders", self.guard_encoders,
            encoder_arrays(encoder_wire(self.model)), self._on_encoders, CHAIN_INPUT)
        raw = (self.input_states, self.input_setpoints, self.input_encoders)
        self.setpoint_sub = self.input_setpoints.sub
        self.instants.setpoints_matched = lambda: self.setpoint_sub.get_publisher_count() > 0
        self.create_subscription(ReferenceTrajectory, "/reference", self._on_reference,
                                 LATCHED)
        self.create_subscription(String, "/pendulum_controller/mode", self._on_mode, EVENTS)
        self.create_subscription(Bool, "/drive/fault/active", self._on_drive_fault, LATCHED)
        self.pub_drive_reset = self.create_publisher(String, "/drive/reset_request", STREAM)
        self.create_service(Trigger, "/emergency_stop", self._on_emergency_stop)
        self.create_service(Trigger, "/reset", self._on_reset)
        guards = (self.guard_states, self.guard_setpoints, self.guard_encoders,
                  self.guard_reference)
        self.health = Health(self, [i.sub for i in raw], lambda: {
            "following": not self.instants.stop.engaged, "stop_reason": self.stop_reason,
            # the control instant the arm began to stop at (-1: following)
            "stopped_since_ns": self.instants.stopped_since_ns,
            # the newest stamp of each input it has had (-1: none yet): what a stop for a
            # stale input is measured from
            "last_joint_state_ns": _newest(self.instants.joint_states_watch),
            "last_setpoint_ns": _newest(self.instants.setpoints_watch),
            "emergency_stop": self.instants.emergency_stop,
            "drive_fault": self.instants.drive_fault,
            "late_answers": self.instants.late_answers, "commands": self.commands,
            "rejected": sum(g.rejected_total for g in guards),
            **law_diagnostics(self.law)}, guards,
            tuple(i.senders for i in raw))
        self.stop_reason = ""
        if p["mode"] == "lockstep":
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(p["answer_timeout"] / 4.0, self._on_timer, clock=wall)

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    # -- inputs -------------------------------------------------------------------
    def _on_reference(self, msg: ReferenceTrajectory) -> None:
        checked = self.guard_reference.check(msg, self._now())
        if checked is not None:
            self.track.add(*checked)

    def _on_mode(self, msg: String) -> None:
        self.recovering = msg.data in (ABORTED, DAMPING)
        if self.recovering:
            self.track.abandon()

    def _on_drive_fault(self, msg: Bool) -> None:
        self.instants.drive_fault = bool(msg.data)
        if msg.data:
            self.track.abandon()

    def _on_encoders(self, data: bytes) -> None:
        taken = self.input_encoders.take(data, self._now())
        if taken is not None:
            stamp_ns, arrays = taken
            self._publish(self.instants.on_encoders(stamp_ns, arrays.counts, time.monotonic()))

    def _on_joint_state(self, data: bytes) -> None:
        taken = self.input_states.take(data, self._now())
        if taken is not None:
            self._publish(self.instants.on_joint_state(*taken, time.monotonic()))

    def _check_setpoint(self, msg: JointState, now_ns: int):
        qd_set, code, why = check_joint_array(msg, self.actuated, "velocity", now_ns)
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if qd_set is not None and stamp_ns % self.control_ns:
            return None, "grid", f"stamp {stamp_ns / NS:.6f} s is not a control instant"
        return qd_set, code, why

    def _on_setpoint(self, data: bytes) -> None:
        taken = self.input_setpoints.take(data, self._now())
        if taken is not None:
            self._publish(self.instants.on_setpoint(*taken, time.monotonic()))

    def _on_timer(self) -> None:
        answers = self.instants.on_timer(time.monotonic())
        if answers:
            self.get_logger().warning(
                f"no joint state or set-point for t = {answers[0].stamp_ns / NS:.3f} s "
                "within answer_timeout: answering with what is there",
                throttle_duration_sec=2.0)
        self._publish(answers)

    # -- services -------------------------------------------------------------------
    def _on_emergency_stop(self, request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        active = self.instants.emergency_stop
        response.message = ("emergency stop already active" if active else
                            "emergency stop: the arm decelerates to rest; /reset to resume")
        if not active:
            self.instants.emergency_stop = True
            self.track.abandon()
            self.pub_stop.publish(Bool(data=True))
            self.get_logger().error(response.message)
        return response

    def _on_reset(self, request, response: Trigger.Response) -> Trigger.Response:
        done = []
        if self.instants.emergency_stop:
            self.instants.emergency_stop = False
            self.pub_stop.publish(Bool(data=False))
            done.append("emergency stop released")
        if self.instants.drive_fault:
            self.pub_drive_reset.publish(String(data=f"{self.get_name()}: /reset"))
            done.append("drive reset requested (the drive releases its brakes once "
                        "this node's commands reach it)")
        response.success = bool(done)
        response.message = "; ".join(done) or "no emergency stop or drive fault to reset"
        if done:
            self.get_logger().info(response.message)
        return response

    # -- commands -------------------------------------------------------------------
    def _publish(self, answers: list[Answer]) -> None:
        for answer in answers:
            self._command(answer)

    def _command(self, a: Answer) -> None:
        """Publish the torques of one answered instant."""
        n = self.n_arm
        if a.stop is None:
            ref, t_rel = self.track.reference_at(a.stamp_ns)
            motion = held_reference_sample(ref, t_rel, self.control_ns / NS)
            if not self.recovering:
                tau, why = run_law(lambda: self.law.torque(a.qd[:n], a.qd_set, motion.effort,
                                                           (a.q, a.qd), motion))
                if why:  # a bad input of a kind: stop the arm, name the loop
                    a = self.instants.law_failed(a, f"velocity loop {self.law_name!r} {why}")
                    self.get_logger().error(a.stop[1])
        if a.stop is not None:
            level, self.stop_reason = a.stop
            effort_ref = held_arm_torque(self.dynamics.mass_matrix(a.q),
                                         self.dynamics.bias_torque(a.q, a.qd), a.qdd_set)
            self.health.set(WARN if level == CORE_WARN else ERROR, self.stop_reason)
        else:
            self.stop_reason = ""
            effort_ref = motion.effort
            self.health.set(OK, "following the velocity set-points")
        if a.stop is not None or self.recovering:
            # The paper's loop; the chosen one is reset, to follow again from a clean state.
            if not self.instants.law_fault:
                self.law.reset()
            tau = self.safe_loop.torque(a.qd[:n], a.qd_set, effort_ref, (a.q, a.qd))
        self.commands += 1
        self.pub.publish(self.out.write(a.stamp_ns, effort=tau))


def _newest(watch) -> int:
    return -1 if watch.last_ns is None else watch.last_ns


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-joint-controller", "joint_controller",
        "Low-level joint velocity loop (paper §5): /joint_states + /joint_velocity_setpoint "
        "+ /reference → /joint_efforts (τ^r + K(q̇_set − q̇)), every control period; stops "
        "the arm safely on stale inputs or /emergency_stop (/reset resumes).", argv)
    return spin_node(lambda ctx: JointControllerNode(context=ctx), rclpy_args)
