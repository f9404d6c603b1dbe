"""Which control instant the joint controller answers, when, and with what (no rclpy).

The joint controller (nodes/joint_controller.py) answers each control instant (a
measurement stamp on the control grid) with one torque command. This class pairs the
velocity set-point of an instant with the joint state of the same stamp (whichever
arrives second triggers the answer, so the result does not depend on delivery order),
decides when an instant must be answered without one of them, and whether the arm
follows the set-points or is stopped (core/safety.SafeStop), judged on measurement
stamps:
- no velocity set-point or joint state yet (start-up: the arm is held): WARN;
- set-points or joint states stale, the newest more than `stale_ns` older than the
  instant: ERROR (without joint states the arm is measured from the encoders,
  core/safety.CountFallback);
- emergency stop, or the drive faulted (its brakes hold the arm): ERROR, until reset;
- the velocity loop failed (`law_failed`: it raised, or its torques were not finite):
  ERROR, latched for the node's life (the law is not run again).

When an instant is answered without its inputs depends on the simulator's mode:
- realtime: by its deadline, the next measurement (the simulator applies then whatever
  command has come): the newest set-point if it is not stale, else the stop ramp, and
  the joint state of the instant or else the encoders'. Nothing is waited for longer.
- lockstep: the simulator waits for the command, so an input that is publishing (heard
  within `answer_timeout` wall seconds) is waited for, whatever the answer then is, and
  every live node keeps pace with the simulator (before the first set-point, a matched
  pendulum controller counts as publishing: a lockstep run that answered its first
  instants without it would not be deterministic); a silent one is not (the arm is then
  measured from the encoders at once, or stopped on the joint state alone). An instant
  still without its inputs `answer_timeout` wall seconds after its measurement is
  answered with what there is (`on_timer`).
Every method returns the answers due (usually none or one), oldest first.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .safety import CountFallback, SafeStop, Watchdog

WARN, ERROR = "WARN", "ERROR"
#: Joint states and set-points kept while waiting for their partner of the same instant.
BUFFER = 8


@dataclass
class Answer:
    stamp_ns: int
    q: np.ndarray                 # the measurement of the instant (every joint)
    qd: np.ndarray
    qd_set: np.ndarray            # arm joint speeds to follow (rad/s)
    qdd_set: np.ndarray | None    # the stop ramp's acceleration; None while following
    stop: tuple[str, str] | None  # (WARN | ERROR, why) while the arm is stopped
    late: bool = False            # answered at its deadline without all its inputs


class ControlInstants:
    def __init__(self, control_ns: int, stale_ns: int, stop: SafeStop,
                 fallback: CountFallback, *, realtime: bool, answer_timeout: float):
        self.control_ns = int(control_ns)
        self.stop = stop
        self.fallback = fallback
        self.realtime = realtime
        self.answer_timeout = float(answer_timeout)
        self.n_arm = len(stop.lower)
        self.joint_states_watch = Watchdog(stale_ns)
        self.setpoints_watch = Watchdog(stale_ns)
        self.states: OrderedDict[int, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self.setpoints: OrderedDict[int, np.ndarray] = OrderedDict()
        self.last_setpoint: np.ndarray | None = None  # the newest, held if one is late
        self.last_command_ns = -1
        self.pending: tuple[int, float] | None = None  # (instant, wall time measured)
        self.last_state_wall = -float("inf")  # wall times the newest joint state and
        self.last_setpoint_wall = -float("inf")  # set-point came
        self.emergency_stop = False
        self.drive_fault = False
        self.law_fault = ""  # why the velocity loop cannot be trusted any more
        self.late_answers = 0
        #: Lockstep: an instant waited answer_timeout for its joint state in vain, and none
        #: has come since. The next instants are measured from the encoders at once:
        #: waiting would give each the same answer an answer_timeout later, until the
        #: joint states are stale in sim time (a dead derivator: seconds per instant).
        self.joint_states_silent = False
        #: Whether a set-point publisher is matched (the node's subscription knows).
        self.setpoints_matched: Callable[[], bool] = lambda: False

    @property
    def stopped_since_ns(self) -> int:
        """The control instant the arm began to stop at; -1 while following."""
        return round(self.stop.t0 * 1e9) if self.stop.engaged else -1

    # -- inputs ---------------------------------------------------------------------
    def on_encoders(self, stamp_ns: int, counts, wall: float) -> list[Answer]:
        answers = []
        if self.realtime and self.pending is not None and self.pending[0] < stamp_ns:
            answers += self._at_deadline(self.pending[0])  # before the next measurement
        self.fallback.update(stamp_ns, counts)
        if stamp_ns % self.control_ns or stamp_ns <= self.last_command_ns:
            return answers
        watch = self.joint_states_watch
        stale = watch.seen and watch.stale(stamp_ns) and (
            self.realtime or not self._alive(self.last_state_wall, wall))
        if stale or self.joint_states_silent:
            answers.append(self._answer(stamp_ns, *self.fallback.state()))
        else:
            self.pending = (stamp_ns, wall)
        return answers

    def on_joint_state(self, stamp_ns: int, state, wall: float) -> list[Answer]:
        self.joint_states_silent = False
        self.joint_states_watch.feed(stamp_ns)
        self.last_state_wall = wall
        if stamp_ns % self.control_ns or stamp_ns <= self.last_command_ns:
            return []
        self.states[stamp_ns] = state
        _trim(self.states)
        if stamp_ns in self.setpoints or not self._setpoints_coming(stamp_ns, wall):
            return [self._answer(stamp_ns, *state)]
        return []

    def on_setpoint(self, stamp_ns: int, qd_set: np.ndarray, wall: float) -> list[Answer]:
        """A set-point on the control grid (the node refuses others)."""
        if self.setpoints_watch.last_ns is None or stamp_ns >= self.setpoints_watch.last_ns:
            self.last_setpoint = qd_set  # the newest, even for an instant answered without it
        self.setpoints_watch.feed(stamp_ns)
        self.last_setpoint_wall = wall
        if stamp_ns <= self.last_command_ns:
            return []  # that instant was answered without it
        self.setpoints[stamp_ns] = qd_set
        _trim(self.setpoints)
        if stamp_ns in self.states:
            return [self._answer(stamp_ns, *self.states[stamp_ns])]
        return []

    def on_timer(self, wall: float) -> list[Answer]:
        """Lockstep: answer an instant whose inputs did not come within answer_timeout."""
        if self.pending is None:
            return []
        stamp_ns, since = self.pending
        if stamp_ns <= self.last_command_ns:
            self.pending = None
        elif not self.realtime and wall - since > self.answer_timeout:
            return self._at_deadline(stamp_ns)
        return []

    def _setpoints_coming(self, stamp_ns: int, wall: float) -> bool:
        """Whether the set-point of this instant is worth waiting for at all."""
        if self.realtime:  # until the deadline, unless there is none to wait for
            watch = self.setpoints_watch
            return watch.seen and not watch.stale(stamp_ns)
        if self.last_setpoint_wall == -float("inf"):
            return self.setpoints_matched()
        return self._alive(self.last_setpoint_wall, wall)

    def _alive(self, heard_wall: float, wall: float) -> bool:
        return wall - heard_wall <= self.answer_timeout

    # -- answers ----------------------------------------------------------------------
    def _at_deadline(self, stamp_ns: int) -> list[Answer]:
        self.late_answers += 1
        state = self.states.get(stamp_ns)
        self.joint_states_silent = not self.realtime and state is None
        q, qd = state or self.fallback.state()
        return [self._answer(stamp_ns, q, qd, late=True)]

    def stop_reason(self, stamp_ns: int) -> tuple[str, str] | None:
        """(level, why) if the arm must be stopped at this instant, else None."""
        if self.drive_fault:
            return ERROR, "drive fault: the drive's brakes hold the arm (call /reset)"
        if self.emergency_stop:
            return ERROR, "emergency stop (call /reset to resume)"
        if self.law_fault:
            return ERROR, f"{self.law_fault}: arm stopped (restart the joint controller)"
        for watch, what in ((self.joint_states_watch, "joint states"),
                            (self.setpoints_watch, "velocity set-points")):
            if not watch.seen:
                return WARN, f"holding the arm: no {what} yet"
            if watch.stale(stamp_ns):
                return ERROR, (f"{what} stale (none for more than "
                               f"{watch.stale_ns / 1e9:g} s): arm stopped")
        return None

    def _answer(self, stamp_ns: int, q, qd, late: bool = False) -> Answer:
        stop = self.stop_reason(stamp_ns)
        t = stamp_ns / 1e9
        if stop is not None:
            qd_set, qdd_set = self._stopping(t, q, qd)
        else:
            self.stop.release()
            qd_set, qdd_set = self.setpoints.get(stamp_ns, self.last_setpoint), None
        self.last_command_ns = stamp_ns
        self.pending = None
        for buffer in (self.states, self.setpoints):
            for k in [k for k in buffer if k <= stamp_ns]:
                del buffer[k]
        return Answer(stamp_ns, q, qd, qd_set, qdd_set, stop, late)

    def law_failed(self, answer: Answer, why: str) -> Answer:
        """The velocity loop failed on `answer` (a following one): the same instant
        answered as a stop, and every one after it (`law_fault`, latched)."""
        self.law_fault = why
        qd_set, qdd_set = self._stopping(answer.stamp_ns / 1e9, answer.q, answer.qd)
        return replace(answer, qd_set=qd_set, qdd_set=qdd_set,
                       stop=self.stop_reason(answer.stamp_ns))

    def _stopping(self, t: float, q, qd) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_arm
        if not self.stop.engaged:
            self.stop.engage(t, q[:n], qd[:n])
        return self.stop.setpoint(t, q[:n])


def _trim(buffer: OrderedDict) -> None:
    while len(buffer) > BUFFER:
        buffer.popitem(last=False)
