"""A client that triggers a manoeuvre through `/plan` and follows it to its outcome.

It watches `/pendulum_state` (angle, |H − H^r|) and `/joint_efforts` (torques) and
judges the run with `twokpi.analysis.outcome` once the manoeuvre and a settling time
are over (sim time; /clock ends it CLOCK_MARGIN later if the controllers fall silent).
The run fails as aborted if, once it has started, the pendulum controller reports an
abort or a recovery (modes aborted, damping, settling), or a controller reports an
ERROR on /diagnostics (its message is the reason; the simulator's ERROR is a drive
fault): the first reason is reported at once (progress line), and the run is still
followed to its planned end, so that its figures cover the same window whatever
happened. A run whose /clock stops for CLOCK_SILENCE wall seconds (the simulator died)
ends at once, failed. Used by `twokpi-swing`, the demo and the
integration tests.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from twokpi_interfaces.msg import PendulumState
from twokpi_interfaces.srv import PlanManeuver

from twokpi.analysis.outcome import Outcome, swing_time_of
from twokpi.core.safety import ABORTED, DAMPING, SETTLING
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.qos import STREAM
from twokpi.nodes.senders import SenderCheck

#: The nodes whose ERROR on /diagnostics ends a manoeuvre as failed.
CONTROLLERS = ("joint_controller", "pendulum_controller", "sim")
#: Wall seconds without /clock after which a run is over: longer than a lockstep
#: simulator waits for a missing command (lockstep_timeout, 5 s).
CLOCK_SILENCE = 10.0
#: Sim seconds after the end that /clock ends the run without the pendulum states (these
#: trail /clock a little, and must normally end it, with every sample).
CLOCK_MARGIN = 0.5
#: Wall seconds a matched stream may stay silent before a request is sent without it.
QUIET = 1.0


class SwingClient(Node):
    def __init__(self, context=None, settle_time: float = 1.0,
                 progress: Callable[[str], None] | None = None):
        super().__init__("swing_client", context=context)
        self.settle_time = settle_time
        self.progress = progress or (lambda line: None)
        self.client = self.create_client(PlanManeuver, "/plan")
        self.effort_senders = SenderCheck(self, "/joint_efforts")
        self._streams = (
            self.create_subscription(PendulumState, "/pendulum_state", self._on_state, STREAM),
            self.create_subscription(JointState, "/joint_efforts", self._on_effort, STREAM,
                                     event_callbacks=self.effort_senders.event_callbacks()))
        self.effort_senders.attach(self._streams[1])
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, STREAM)
        self.create_subscription(Clock, "/clock", self._on_clock, STREAM)
        self.last_clock_wall = time.monotonic()
        self.create_timer(1.0, self._check_clock,
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.future = None
        self.response: PlanManeuver.Response | None = None
        self.outcome: Outcome | None = None
        self.start_ns = 0
        self.end_ns = 0
        self.done = False
        self.aborted = ""
        self._next_progress = 0.0
        # Messages that arrive between the request and its answer: the manoeuvre may
        # already have started by then (a lockstep simulator runs ahead of wall time).
        self._early_states: list[PendulumState] = []
        self._early_efforts: list[JointState] = []
        # The streams heard before the request: a subscription that has not yet
        # received from its publisher would silently miss the manoeuvre's first samples.
        self._heard: set[str] = set()
        self._following_checked = False  # whether the first state tracked our plan

    def listening(self) -> bool:
        """True once both followed streams have delivered a message to this client."""
        return self._heard >= {"/pendulum_state", "/joint_efforts"}

    def wait_listening(self, spin_once: Callable[..., None], timeout: float) -> bool:
        """Spin until both followed streams reach this client; False if no publisher of
        them matched within `timeout` wall seconds.

        Call it before `request`: DDS matching of a new subscription trails the graph
        view (a service can answer before the streams reach this client), and a stream
        not yet delivered would miss the manoeuvre's first samples. A publisher that is
        matched but silent for QUIET seconds (a node without its inputs, whose fault the
        planner will report) is not waited for longer.
        """
        deadline = time.monotonic() + timeout
        while not all(sub.get_publisher_count() for sub in self._streams):
            if time.monotonic() >= deadline:
                return False
            spin_once(timeout_sec=0.05)
        quiet_until = time.monotonic() + QUIET
        while not self.listening() and time.monotonic() < quiet_until:
            spin_once(timeout_sec=0.05)
        return True

    def request(self, maneuver: str, radius: float = 0.0, hold_time: float = 0.0,
                start_delay: float = 0.0):
        req = PlanManeuver.Request(maneuver=maneuver, radius=radius, hold_time=hold_time,
                                   start_delay=start_delay)
        self.maneuver, self.hold_time = maneuver, hold_time
        self.future = self.client.call_async(req)
        self.future.add_done_callback(self._on_response)
        return self.future

    def _on_response(self, future) -> None:
        self.response = future.result()
        if not self.response.success:
            self.done = True
            return
        self.start_ns = stamp_to_ns(self.response.start_time)
        self.end_ns = self.start_ns + int((self.response.duration + self.settle_time) * NS)
        duration = self.response.duration
        swing_time = swing_time_of(self.maneuver, duration, self.hold_time)
        self.outcome = Outcome(self.maneuver, swing_time, self.hold_time, duration)
        for msg in self._early_efforts:
            self._on_effort(msg)
        for msg in self._early_states:
            self._on_state(msg)
        self._early_states, self._early_efforts = [], []

    def _tracking(self, stamp_ns: int) -> bool:
        return self.outcome is not None and not self.done and stamp_ns >= self.start_ns

    def _waiting_for_answer(self) -> bool:
        return self.future is not None and self.response is None

    def _on_state(self, msg: PendulumState) -> None:
        if self.future is None:
            self._heard.add("/pendulum_state")
            return
        if self._waiting_for_answer():
            self._early_states.append(msg)
            return
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if not self._tracking(stamp_ns):
            return
        p = msg.position_error
        self.outcome.add((stamp_ns - self.start_ns) / NS, msg.angle_from_up,
                         math.sqrt(p.x * p.x + p.y * p.y + p.z * p.z))
        if msg.mode in (ABORTED, DAMPING, SETTLING):
            self._abort("the pendulum controller aborted the manoeuvre")
        t_rel = (stamp_ns - self.start_ns) / NS
        if not self._following_checked and msg.mode != ABORTED:
            self._following_checked = True
            if msg.maneuver != self.maneuver or abs(msg.t_rel - t_rel) > 1e-6:
                self._abort("the pendulum controller is not following the plan (it "
                            f"follows {msg.maneuver or 'none'}): it refused the "
                            "reference, see its log and /diagnostics")
        if t_rel >= self._next_progress:
            self._next_progress += 0.5
            total = self.response.duration + self.settle_time
            self.progress(f"t = {t_rel:5.2f} / {total:.2f} s  "
                          f"angle from up {math.degrees(msg.angle_from_up):6.1f}°  "
                          f"|H − H^r| {1e3 * math.sqrt(p.x**2 + p.y**2 + p.z**2):6.1f} mm")
        if stamp_ns >= self.end_ns:
            self.done = True

    def _abort(self, why: str) -> None:
        if not self.aborted:
            self.aborted = why
            self.progress(f"ABORTED: {why}")

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.outcome is None or self.done or self.aborted:
            return
        for status in msg.status:
            if status.name in CONTROLLERS and status.level == DiagnosticStatus.ERROR:
                self._abort(f"{status.name}: {status.message}")

    def _check_clock(self) -> None:
        if self.outcome is not None and not self.done and \
                time.monotonic() - self.last_clock_wall > CLOCK_SILENCE:
            self._abort(f"no /clock for {CLOCK_SILENCE:g} s: the simulator stopped")
            self.done = True

    def _on_clock(self, msg: Clock) -> None:
        self.last_clock_wall = time.monotonic()
        if self.outcome is not None and \
                stamp_to_ns(msg.clock) >= self.end_ns + int(CLOCK_MARGIN * NS):
            self.done = True

    def _on_effort(self, msg: JointState) -> None:
        if self.effort_senders.check().code:
            return  # maybe not the joint controller's (the simulator refuses it too)
        if self.future is None:
            self._heard.add("/joint_efforts")
        elif self._waiting_for_answer():
            self._early_efforts.append(msg)
        elif self._tracking(stamp_to_ns(msg.header.stamp)):
            self.outcome.add_torque(np.asarray(msg.effort))

    def summary(self) -> dict:
        if self.response is None:
            return {"success": False, "message": "no answer from /plan"}
        if not self.response.success:
            return {"success": False, "refused": True, "message": self.response.message}
        out = self.outcome.summary()
        if self.aborted:
            out.update(success=False, message=self.aborted)
        out["duration"] = self.response.duration
        out["s_c"] = self.response.s_c
        out["t_c"] = self.response.t_c
        return out
