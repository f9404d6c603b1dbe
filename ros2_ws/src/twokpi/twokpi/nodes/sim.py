"""The hardware simulator node: the pybullet plant behind the real robot's interfaces.

Publishes what the robot's electronics give (paper §6.1): `/encoders` every
measurement period, `/clock` at the same instants (the simulator owns time), and for
tools only `/ground_truth/joint_states`, `/tf` (the moving URDF joints, core/tf_tree.py),
`/tf_static` (the fixed ones) and `/robot_description`. Applies
`/joint_efforts` with a zero-order hold.

Two modes (parameter `mode`):
- lockstep: at each control instant the simulator waits for the effort command stamped
  with that instant's measurement time before stepping on; deterministic, as fast as
  the CPU allows. A command that does not come within `lockstep_timeout` wall seconds
  is logged and the last one is held, so a missing controller cannot hang the graph.
- realtime: a thread of its own paces the physics by absolute wall-clock deadlines
  (sim/pacing.py); whatever command has arrived is used.

`/clock` is published every `clock_period` (by default every 12 ms, one measurement
after each control instant, off the control chain's path): the nodes act on measurement
stamps, and judge them against their /clock with a tolerance
(nodes/validation.CLOCK_TOLERANCE_NS) longer than the gap. Ground truth and
`/tf` are only computed while someone subscribes to them.

The drive's watchdog (core/drive.py): an effort command older than `command_timeout`
(sim time) at a measurement instant, or in lockstep one that did not come within
`lockstep_timeout`, is a drive fault: motor torque off, holding brakes on (the plant's
HoldingBrake stops the arm and holds it), ERROR on /diagnostics with the reason, the
log, and latched `/drive/fault/active` (std_msgs/Bool) for the controllers and the
planner. It stays so until a reset (the `/drive/reset` service, or a message on
`/drive/reset_request`, which the joint controller's `/reset` sends) comes while the
commands are fresh again.

Effort commands are checked (nodes/validation.py) and taken from the joint controller
only, like a drive listening to one controller: another publisher's are rejected and
counted ("foreign"). /encoders, /joint_efforts, the ground truth and /tf travel as CDR
bytes read and written in place (nodes/streams.py, wire/); ground truth and /tf are
published off the lock the pacing thread and the command callback share.

Physics starts once the control chain is connected (`wait_for_controller`) and, with
`start_paused`, once someone calls `/sim/start` (std_srvs/Trigger): the graph script
does so when every node, the recorder included, has subscribed to every topic.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from twokpi_interfaces.msg import EncoderState

from twokpi.core.drive import DriveWatchdog, HoldingBrake
from twokpi.core.model import load_robot_model
from twokpi.core.tf_tree import TfTree, Transform
from twokpi.nodes.convert import NS, ns_to_stamp, seconds_to_ns
from twokpi.nodes.health import ERROR, OK, Health
from twokpi.nodes.param_schema import SIM
from twokpi.nodes.params import check_multiple, declare
from twokpi.nodes.qos import LATCHED, STREAM
from twokpi.nodes.runner import ConfigError, parse_node_args, spin_node
from twokpi.nodes.streams import encoder_wire, joint_arrays, joint_wire, raw_input
from twokpi.nodes.validation import CLOCK_TOLERANCE_NS, InputGuard, check_joint_array
from twokpi.sim.pacing import Deadlines, PacingThread
from twokpi.sim.plant import PybulletPlant
from twokpi.sim.timing import TimingStats
from twokpi.wire.tf_message import TfMessageWire


def _tf_message(transforms: list[Transform], stamp) -> TFMessage:
    msg = TFMessage()
    for t in transforms:
        tf = TransformStamped()
        tf.header.stamp = stamp
        tf.header.frame_id = t.parent
        tf.child_frame_id = t.child
        tf.transform.translation.x, tf.transform.translation.y, \
            tf.transform.translation.z = (float(v) for v in t.translation)
        r = tf.transform.rotation
        r.x, r.y, r.z, r.w = (float(v) for v in t.rotation)
        msg.transforms.append(tf)
    return msg


class SimNode(Node):
    def __init__(self, context=None, parameter_overrides=None, plant_kwargs=None):
        super().__init__("sim", context=context, parameter_overrides=parameter_overrides)
        # The simulator is the source of /clock: its own timers run on the wall clock.
        self.set_parameters([Parameter("use_sim_time", value=False)])
        p = declare(self, SIM)
        self.mode = p["mode"]
        physics_dt, control = p["physics_dt"], p["control_period"]
        self.lockstep_timeout = p["lockstep_timeout"]
        self.wait_for_controller, self.paused = p["wait_for_controller"], p["start_paused"]
        # The encoders' period is the robot's (robot.yaml), as for the controllers.
        self.model = load_robot_model()
        measurement = self.model.measurement_period
        if seconds_to_ns(measurement) % seconds_to_ns(physics_dt):
            raise ConfigError(f"parameter 'physics_dt' of node 'sim' is {physics_dt:g}: it "
                              f"must divide the robot's measurement period {measurement:g} s")
        check_multiple(self, "control_period", control, "robot's measurement period",
                       measurement)
        check_multiple(self, "tf_period", p["tf_period"], "physics_dt", physics_dt)
        check_multiple(self, "clock_period", p["clock_period"], "robot's measurement period",
                       measurement)
        if seconds_to_ns(p["clock_period"] - measurement) >= CLOCK_TOLERANCE_NS:
            raise ConfigError(f"parameter 'clock_period' of node 'sim' is "
                              f"{p['clock_period']:g} s: the nodes refuse stamps more than "
                              f"{CLOCK_TOLERANCE_NS / 1e9:g} s ahead of their /clock, so it "
                              f"must be under that plus the measurement period")

        self.step_ns = seconds_to_ns(physics_dt)
        self.measurement_ns = seconds_to_ns(measurement)
        control_ns = seconds_to_ns(control)
        tf_ns = seconds_to_ns(p["tf_period"])
        clock_ns = seconds_to_ns(p["clock_period"])
        self.steps_per_measurement = self.measurement_ns // self.step_ns
        self.measurements_per_control = control_ns // self.measurement_ns
        self.measurements_per_tf = max(1, tf_ns // self.measurement_ns)
        self.measurements_per_clock = clock_ns // self.measurement_ns
        # /clock one measurement after the instants the chain acts on, not with them:
        # every node takes each /clock, and at a control instant that would put five
        # deliveries in front of the chain's own.
        self.clock_phase = 1 % self.measurements_per_clock

        try:
            self.drive = DriveWatchdog(seconds_to_ns(p["command_timeout"]), control_ns)
            brake = HoldingBrake(p["brake_torque"], p["brake_stiffness"], p["brake_damping"])
        except ValueError as err:
            raise ConfigError(f"drive of node 'sim': {err}") from None
        kwargs = dict(initial_phi=tuple(p["initial_phi"]), mass_scale=p["mass_scale"],
                      joint_friction=p["joint_friction"], brake=brake)
        kwargs.update(plant_kwargs or {})
        self.plant = PybulletPlant(self.model, physics_dt, **kwargs)
        self.names = list(self.model.joint_names)
        self.actuated = list(self.model.actuated_names)
        self._clock_msg = ClockMsg()
        self._encoder_out = encoder_wire(self.model)
        self._truth = joint_wire("/ground_truth/joint_states", self.model)

        self.pub_clock = self.create_publisher(ClockMsg, "/clock", STREAM)
        self.pub_encoders = self.create_publisher(EncoderState, "/encoders", STREAM)
        self.pub_truth = self.create_publisher(JointState, "/ground_truth/joint_states", STREAM)
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 10)
        self.tf_tree = TfTree(self.model)
        self._tf_out = TfMessageWire(
            (t.parent, t.child) for t in self.tf_tree.moving_transforms(np.zeros(len(self.names))))
        self.pub_tf_static = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self.pub_tf_static.publish(_tf_message(self.tf_tree.static, ns_to_stamp(0)))
        self.pub_description = self.create_publisher(String, "/robot_description", LATCHED)
        self.pub_description.publish(String(data=self.model.urdf_text))
        self.guard = InputGuard(
            self, "/joint_efforts",
            lambda m, now: check_joint_array(m, self.actuated, "effort", now))
        self.input = raw_input(self, JointState, "/joint_efforts", self.guard,
                               joint_arrays(joint_wire("/joint_efforts", self.model)),
                               self._on_effort, STREAM)
        self.create_service(Trigger, "/sim/start", self._on_start)
        self.pub_drive = self.create_publisher(Bool, "/drive/fault/active", LATCHED)
        self.pub_drive.publish(Bool(data=False))
        self.create_service(Trigger, "/drive/reset", self._on_drive_reset)
        self.create_subscription(String, "/drive/reset_request", self._on_drive_reset_request,
                                 STREAM)

        self.timing = TimingStats()
        # The pacing thread and the executor's callbacks share the plant and the timing.
        # Re-entrant: a drive fault found by the pacing thread (under the lock) is
        # reported at once, and the report reads the timing figures (under the lock).
        self._lock = threading.RLock()
        self.health = Health(self, [self.input.sub], lambda: {
            "sim_time": self.t_ns / 1e9, "commands_applied": self.commands_applied,
            "commands_rejected": self.guard.rejected_total,
            "lockstep_timeouts": self.lockstep_timeouts,
            "drive_fault": self.drive.fault, "drive_fault_at_ns": self.drive.fault_ns,
            "drive_last_command_ns": -1 if self.drive.last_command_ns is None
            else self.drive.last_command_ns,  # -1 like drive_fault_at_ns: none yet
            "realtime_instants_dropped": self._pacing.deadlines.dropped if self._pacing else 0,
            "timing": json.dumps(self._timing_summary())}, (self.guard,), (self.input.senders,))
        self.t_ns = 0
        self.measurement_index = 0
        self.awaiting_ns: int | None = None
        self.awaiting_since = 0.0
        self.started = False
        self.commands_applied = 0
        self.lockstep_timeouts = 0
        self._pacing: PacingThread | None = None
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(0.01, self._maybe_start, clock=wall)
        self._watch_timer = None
        if self.mode == "lockstep":
            self._watch_timer = self.create_timer(0.05, self._check_lockstep, clock=wall)
        self.get_logger().info(
            f"pybullet plant ready ({self.mode}, physics {physics_dt * 1e3:g} ms, "
            f"measurements every {measurement * 1e3:g} ms)")

    def _timing_summary(self) -> dict:
        with self._lock:  # the pacing thread feeds the figures meanwhile
            timing = self.timing.copy()
        return timing.summary()

    # -- start-up ---------------------------------------------------------------
    def _controller_connected(self) -> bool:
        """The whole chain is there: encoders read, set-points and efforts published."""
        return (self.pub_encoders.get_subscription_count() > 0
                and self.count_publishers("/joint_velocity_setpoint") > 0
                and self.count_publishers("/joint_efforts") > 0
                and self.input.senders.poll().code == "")

    def _on_start(self, request, response: Trigger.Response) -> Trigger.Response:
        response.success = self.paused
        response.message = "starting" if self.paused else "already started"
        self.paused = False
        return response

    def _maybe_start(self) -> None:
        if self.paused or (self.wait_for_controller and not self._controller_connected()):
            return
        self._start_timer.cancel()
        self.started = True
        self.get_logger().info("controller connected: physics running")
        start_ns = time.monotonic_ns()
        self._measure()
        if self.mode == "lockstep":
            self._lockstep_after_measurement()
        else:
            self._pacing = PacingThread(Deadlines(self.measurement_ns, start_ns),
                                        self._realtime_instant)
            self._pacing.start()

    # -- physics and measurements ---------------------------------------------
    def _advance_one_measurement(self) -> None:
        self.plant.advance(self.steps_per_measurement)
        self.t_ns += self.measurement_ns
        self.measurement_index += 1

    def _measure(self) -> None:
        """Publish /clock, /encoders and the tools' outputs for the instant `t_ns`."""
        self._publish_tools(self._measure_chain())

    def _measure_chain(self) -> tuple | None:
        """/clock and /encoders for the instant `t_ns`; what the tools' outputs need
        (t_ns, the true q and q̇, whether ground truth and /tf are due), or None."""
        wall = time.monotonic()
        if self._is_control_instant():
            self.drive.measured(self.t_ns, wall)
        if self.drive.check(self.t_ns, wall if self.mode == "realtime" else None):
            self._drive_fault()
        sec, nanosec = divmod(self.t_ns, NS)
        if self.measurement_index % self.measurements_per_clock == self.clock_phase:
            self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = sec, nanosec
            self.pub_clock.publish(self._clock_msg)
        reading = self.plant.encoders()
        # No transition yet is NaN in the plant and a zero stamp on the wire.
        last = np.asarray(reading.last_transition, dtype=float)
        last_ns = np.where(np.isnan(last), 0.0, np.round(last * 1e9)).astype(np.int64)
        self.pub_encoders.publish(self._encoder_out.write(
            self.t_ns, reading.counts, last_ns, reading.last_direction))
        self.timing.measurement(time.monotonic(), self.t_ns, self._is_control_instant())
        truth = self.pub_truth.get_subscription_count() > 0
        tf = (self.measurement_index % self.measurements_per_tf == 0
              and self.pub_tf.get_subscription_count() > 0)
        if not (truth or tf):
            return None
        q, qd = self.plant.true_state()
        return self.t_ns, q, qd, truth, tf

    def _publish_tools(self, tools: tuple | None) -> None:
        """Ground truth and /tf, for tools only: in real time, off the simulator's lock,
        so that a command arriving meanwhile is applied without waiting for them."""
        if tools is None:
            return
        t_ns, q, qd, truth, tf = tools
        if truth:
            self.pub_truth.publish(self._truth.write(t_ns, position=q, velocity=qd))
        if tf:
            moving = self.tf_tree.moving_transforms(q)
            self.pub_tf.publish(self._tf_out.write(
                t_ns, [t.translation for t in moving], [t.rotation for t in moving]))

    def _is_control_instant(self) -> bool:
        return self.measurement_index % self.measurements_per_control == 0

    # -- lockstep ---------------------------------------------------------------
    def _lockstep_after_measurement(self) -> None:
        """Step on through measurement instants until one where a command is due."""
        while not self._is_control_instant():
            self._advance_one_measurement()
            self._measure()
        self.awaiting_ns = self.t_ns
        self.awaiting_since = time.monotonic()

    def _lockstep_continue(self) -> None:
        self.awaiting_ns = None
        self._advance_one_measurement()
        self._measure()
        self._lockstep_after_measurement()

    def _check_lockstep(self) -> None:
        if self.awaiting_ns is None:
            return
        if time.monotonic() - self.awaiting_since > self.lockstep_timeout:
            self.lockstep_timeouts += 1
            why = (f"no effort command for t = {self.awaiting_ns / 1e9:.3f} s within "
                   f"{self.lockstep_timeout:g} s")
            self.get_logger().warning(why, throttle_duration_sec=5.0)
            if self.drive.missing(self.awaiting_ns, why):
                self._drive_fault()
            self._lockstep_continue()

    # -- realtime ---------------------------------------------------------------
    def _realtime_instant(self) -> None:
        """One measurement instant, run by the pacing thread at its deadline."""
        with self._lock:
            self._advance_one_measurement()
            tools = self._measure_chain()
        self._publish_tools(tools)

    # -- the drive ----------------------------------------------------------------
    def _drive_fault(self) -> None:
        """The fault reaction: torque off, brakes on, said at once."""
        self.plant.engage_brake()
        self.pub_drive.publish(Bool(data=True))
        self.health.set(ERROR, f"drive fault at t = {self.drive.fault_ns / 1e9:.3f} s: "
                               f"{self.drive.fault}; torque off, brakes on (/reset releases "
                               "them once the joint controller commands again)")

    def _on_drive_reset(self, request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._reset_drive()
        return response

    def _on_drive_reset_request(self, msg: String) -> None:
        self._reset_drive(f" (asked by {msg.data})")

    def _reset_drive(self, asked: str = "") -> tuple[bool, str]:
        with self._lock:  # the pacing thread steps the plant and judges the drive
            released, message = self.drive.reset(self.t_ns)
            if released:
                self.plant.release_brake()
        if released:
            self.pub_drive.publish(Bool(data=False))
            self.health.set(OK, "running")
            self.get_logger().info(message + asked)
        elif self.drive.faulted:
            self.get_logger().warning(message + asked)
        return released, message

    # -- commands ---------------------------------------------------------------
    def _on_effort(self, data: bytes) -> None:
        taken = self.input.take(data, self.t_ns)
        if taken is None:
            return
        stamp_ns, effort = taken
        with self._lock:
            self.plant.set_torques(effort)
            self.drive.command(stamp_ns)
            self.commands_applied += 1
            self.timing.command(time.monotonic(), stamp_ns)
        if self.mode == "lockstep" and self.awaiting_ns is not None \
                and stamp_ns == self.awaiting_ns:
            self._lockstep_continue()

    def close(self) -> None:
        if self._pacing is not None:
            self._pacing.stop()
        self.plant.close()


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-sim", "sim",
        "The 2kπ robot in pybullet: publishes /clock, /encoders, /tf, /tf_static, "
        "/robot_description and /ground_truth/joint_states; applies /joint_efforts.", argv)
    return spin_node(lambda ctx: SimNode(context=ctx), rclpy_args)
