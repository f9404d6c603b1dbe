"""A node that watches what the fault tests judge: truth, commands, modes, diagnostics.

It records, with their sim stamps, the true arm speeds (/ground_truth/joint_states,
what a controller never reads), the newest /joint_states stamp, the joint controller's
torques (/joint_efforts), the
pendulum controller's states and mode changes and every /diagnostics status, and calls
the safety services. Figures are computed from what it recorded, not from the nodes.
The three JointState streams are read as CDR bytes in place, as the nodes read them
(nodes/streams.py; a message of another shape is deserialized): the probe keeps pace
with a lockstep graph on less CPU, which the graph's own nodes then have.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.qos import EVENTS, STREAM
from twokpi.nodes.senders import SenderCheck
from twokpi.nodes.streams import joint_wire
from twokpi_interfaces.msg import PendulumState

N_ARM = 3
MODEL = load_robot_model()


def _reader(topic: str, fields: tuple[str, ...]):
    """bytes -> (stamp, the arrays of `fields`) of a JointState of `topic`."""
    wire = joint_wire(topic, MODEL)

    def read(data: bytes):
        got = wire.read(data)
        if got is not None:
            return got
        msg = deserialize_message(data, JointState)
        return stamp_to_ns(msg.header.stamp), tuple(np.asarray(getattr(msg, f)) for f in fields)
    return read


@dataclass
class Status:
    stamp_ns: int  # the node's sim time when it sent it
    name: str
    level: int
    message: str
    values: dict
    wall: float  # time.monotonic() when the probe got it


class FaultProbe(Node):
    def __init__(self, context):
        super().__init__("fault_probe", context=context)
        self.now_ns = 0
        self.last_joint_state_ns = -1  # the derivator's newest output
        self.joint_state_stamps: list[int] = []
        self.truth: list[tuple[int, np.ndarray]] = []      # (stamp, |q̇| of the arm)
        self.positions: list[tuple[int, np.ndarray]] = []  # (stamp, q of the arm)
        self.efforts: list[tuple[int, np.ndarray]] = []
        self.states: list[PendulumState] = []
        self.modes: list[tuple[int, str]] = []            # (sim time heard, mode)
        self.statuses: list[Status] = []
        self.create_subscription(Clock, "/clock", self._on_clock, STREAM)
        self._read_truth = _reader("/ground_truth/joint_states", ("position", "velocity"))
        self._read_states = _reader("/joint_states", ("position", "velocity"))
        self._read_effort = _reader("/joint_efforts", ("effort",))
        self.create_subscription(JointState, "/ground_truth/joint_states", self._on_truth,
                                 STREAM, raw=True)
        self.effort_senders = SenderCheck(self, "/joint_efforts")
        self.effort_senders.attach(self.create_subscription(
            JointState, "/joint_efforts", self._on_effort, STREAM, raw=True,
            event_callbacks=self.effort_senders.event_callbacks()))
        self.create_subscription(JointState, "/joint_states", self._on_joint_state, STREAM,
                                 raw=True)
        self.create_subscription(PendulumState, "/pendulum_state", self.states.append, STREAM)
        self.create_subscription(String, "/pendulum_controller/mode", self._on_mode, EVENTS)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics,
                                 STREAM)
        self.triggers = {name: self.create_client(Trigger, name)
                         for name in ("/emergency_stop", "/reset")}

    def _on_clock(self, msg: Clock) -> None:
        self.now_ns = max(self.now_ns, stamp_to_ns(msg.clock))

    def _on_truth(self, data: bytes) -> None:
        stamp, (q, qd) = self._read_truth(data)
        self.truth.append((stamp, np.abs(qd[:N_ARM])))
        self.positions.append((stamp, q[:N_ARM]))

    def _on_joint_state(self, data: bytes) -> None:
        stamp, _ = self._read_states(data)
        self.last_joint_state_ns = max(self.last_joint_state_ns, stamp)
        self.joint_state_stamps.append(stamp)

    def _on_effort(self, data: bytes) -> None:
        if not self.effort_senders.check().code:  # what the simulator applies
            stamp, (effort,) = self._read_effort(data)
            self.efforts.append((stamp, effort))

    def _on_mode(self, msg: String) -> None:
        self.modes.append((self.now_ns, msg.data))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.statuses.append(Status(stamp_to_ns(msg.header.stamp), s.name, ord(s.level),
                                        s.message, {kv.key: kv.value for kv in s.values},
                                        time.monotonic()))

    @property
    def mode(self) -> str:
        return self.modes[-1][1] if self.modes else ""

    def rest_time(self, since_ns: int, until_ns: int, speed: float) -> float | None:
        """Sim seconds from `since_ns` until the arm's true speeds stay below `speed` up
        to `until_ns`; None if they do not."""
        after = [(t, v) for t, v in self.truth if since_ns <= t <= until_ns]
        moving = [t for t, v in after if v.max() >= speed]
        if not after or (moving and moving[-1] == after[-1][0]):
            return None
        return ((moving[-1] if moving else since_ns) - since_ns) / NS

    def stop_time(self, since_ns: int, until_ns: int, speed: float,
                  hold_ns: int) -> float | None:
        """Sim seconds from `since_ns` to the first instant from which every arm joint's
        true speed stays below `speed` for `hold_ns` (within `until_ns`); None if none."""
        still_since = None
        for t, v in sorted(((t, v) for t, v in self.truth if since_ns <= t <= until_ns),
                           key=lambda item: item[0]):
            if v.max() >= speed:
                still_since = None
            elif still_since is None:
                still_since = t
            if still_since is not None and t - still_since >= hold_ns:
                return (still_since - since_ns) / NS
        return None

    def peaks(self, since_ns: int, until_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """Max |q̇| (true) and max |τ| (sent) of each arm joint in [since, until]."""
        speed = np.max([v for t, v in self.truth if since_ns <= t <= until_ns], axis=0)
        sent = [np.abs(e) for t, e in self.efforts if since_ns <= t <= until_ns]
        torque = np.max(sent, axis=0) if sent else np.zeros(N_ARM)  # none: a dead controller
        return speed, torque

    def peak_times(self, since_ns: int, until_ns: int) -> np.ndarray:
        """Sim time (ns) of each arm joint's max |q̇| (true) in [since, until]."""
        window = [(t, v) for t, v in self.truth if since_ns <= t <= until_ns]
        return np.array([window[i][0] for i in np.argmax([v for _, v in window], axis=0)])

    def displacement(self, since_ns: int, until_ns: int) -> np.ndarray:
        """Max |q − q(since)| (true) of each arm joint over [since, until]."""
        window = sorted((t, q) for t, q in self.positions if since_ns <= t <= until_ns)
        q0 = window[0][1]
        return np.max([np.abs(q - q0) for _, q in window], axis=0)

    def joint_states_back(self, since_ns: int) -> int | None:
        """Sim time of the derivator's first output after `since_ns` (None: none yet)."""
        return min((t for t in self.joint_state_stamps if t > since_ns), default=None)

    def first_state_in_mode(self, mode: str, since_ns: int) -> int | None:
        """Sim time of the first /pendulum_state after `since_ns` in `mode` (None: none).

        Exact where the probe's own time (`now_ns`, the newest /clock it has taken)
        trails the simulator."""
        return min((stamp_to_ns(s.header.stamp) for s in self.states
                    if s.mode == mode and stamp_to_ns(s.header.stamp) > since_ns), default=None)

    def errors_of(self, name: str) -> list[Status]:
        return [s for s in self.statuses if s.name == name and s.level == 2]

    def latest(self, name: str) -> dict:
        """The key-values of the newest status of node `name` ({} if none yet)."""
        return next((s.values for s in reversed(self.statuses) if s.name == name), {})
