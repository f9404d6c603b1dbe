"""A client that triggers a manoeuvre through `/plan` and follows it to its outcome.

It watches `/pendulum_state` (angle, |H − H^r|) and `/joint_efforts` (torques) and
judges the run with `twokpi.analysis.outcome` once the manoeuvre and a settling time
are over (sim time). Used by `twokpi-swing`, the demo and the integration tests.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from twokpi.analysis.outcome import Outcome, swing_time_of
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.qos import STREAM
from twokpi_interfaces.msg import PendulumState
from twokpi_interfaces.srv import PlanManeuver



class SwingClient(Node):
    def __init__(self, context=None, settle_time: float = 1.0,
                 progress: Callable[[str], None] | None = None):
        super().__init__("swing_client", context=context)
        self.settle_time = settle_time
        self.progress = progress or (lambda line: None)
        self.client = self.create_client(PlanManeuver, "/plan")
        self.create_subscription(PendulumState, "/pendulum_state", self._on_state, STREAM)
        self.create_subscription(JointState, "/joint_efforts", self._on_effort, STREAM)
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
        if self._waiting_for_answer():
            self._early_states.append(msg)
            return
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if not self._tracking(stamp_ns):
            return
        p = msg.position_error
        self.outcome.add((stamp_ns - self.start_ns) / NS, msg.angle_from_up,
                         math.sqrt(p.x * p.x + p.y * p.y + p.z * p.z))
        if msg.mode == "aborted":
            self.aborted = "the pendulum controller aborted the manoeuvre"
            self.done = True
        t_rel = (stamp_ns - self.start_ns) / NS
        if t_rel >= self._next_progress:
            self._next_progress += 0.5
            total = self.response.duration + self.settle_time
            self.progress(f"t = {t_rel:5.2f} / {total:.2f} s  "
                          f"angle from up {math.degrees(msg.angle_from_up):6.1f}°  "
                          f"|H − H^r| {1e3 * math.sqrt(p.x**2 + p.y**2 + p.z**2):6.1f} mm")
        if stamp_ns >= self.end_ns:
            self.done = True

    def _on_effort(self, msg: JointState) -> None:
        if self._waiting_for_answer():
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
