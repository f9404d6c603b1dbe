"""Input checks shared by the nodes: a bad message is rejected and counted, never used.

Every input topic has a check giving the message's values in the order the node needs,
or None with a reason code and a sentence:
- JointState (/joint_states, /joint_velocity_setpoint, /joint_efforts): exactly the
  expected joints (any order), one finite value per joint in each field used;
- EncoderState (/encoders): exactly the robot's joints, consistent array lengths, the
  robot's resolutions, directions in {-1, 0, 1}, no transition after the measurement;
- ReferenceTrajectory (/reference): a known manoeuvre for this robot (names, g, l_H),
  a uniform grid of at least two samples, finite values, unit u, angles and torques
  within the limits, not starting before it arrives;
and every stamp neither in the future nor too far in the past of the node's sim time.

Each periodic stream has one sender (SENDERS): a receiver takes its samples only while
the topic's publishers, as the ROS graph lists them, are exactly that node
(nodes/senders.py); a second publisher (a second controller started by mistake, a test
tool, a teleop node) makes the topic "foreign" until it leaves: its samples and the
genuine ones are refused alike, since nothing in a sample tells them apart, and the
node stops the arm as for any lost input. It guards against mistakes, not attacks:
without SROS2 security nothing stops a node from taking another's name.

Codes: names, length, nonfinite, future, past, resolution, direction, content, foreign;
a node adds its own through its check or InputGuard.reject (grid, order).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from twokpi_interfaces.msg import EncoderState, ReferenceTrajectory

from twokpi.core.model import RobotModel
from twokpi.core.planner.validate import MANEUVERS
from twokpi.core.reference import Reference
from twokpi.nodes.convert import NS, msg_to_reference, stamp_to_ns

# Stamps are measurement instants; the receiving node's /clock may lag a few of them.
CLOCK_TOLERANCE_NS = 20_000_000
DEFAULT_MAX_AGE_NS = 1_000_000_000
#: A reference is stamped by the planner's clock before it plans, and planning holds the
#: planner for up to a second of wall time while a lockstep simulator runs on at several
#: times real time: its stamp may be seconds old when it arrives. What decides is that
#: the manoeuvre starts after it arrives (checked on its start time).
REFERENCE_MAX_AGE_NS = 10_000_000_000
#: Tolerance on the numbers a message shares with the robot model (relative) and on
#: its limits (absolute, rad or N·m): rounding, not a margin.
MODEL_TOLERANCE = 1e-9
#: Wall seconds between two logs of rejected messages on one input.
LOG_INTERVAL = 2.0
#: The node that publishes each periodic stream: the one publisher its receivers accept.
SENDERS = {"/encoders": "sim", "/joint_states": "derivator",
           "/joint_velocity_setpoint": "pendulum_controller",
           "/joint_efforts": "joint_controller"}

Checked = tuple[Any, str, str]


def check_stamp(stamp_ns: int, now_ns: int | None, max_age_ns: int = DEFAULT_MAX_AGE_NS
                ) -> tuple[str, str]:
    """("", "") for a stamp within [now − max_age, now + tolerance], else (code, reason)."""
    if now_ns is None:
        return "", ""
    if stamp_ns > now_ns + CLOCK_TOLERANCE_NS:
        return "future", f"stamp {stamp_ns / NS:.6f} s is in the future (now {now_ns / NS:.6f} s)"
    if stamp_ns < now_ns - max_age_ns:
        return "past", f"stamp {stamp_ns / NS:.6f} s is older than {max_age_ns / NS:g} s"
    return "", ""


def _names_order(names: list[str], expected: list[str]) -> list[int] | None:
    if names == expected:  # the genuine senders' order: the check on every message
        return list(range(len(expected)))
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        return None
    return [names.index(n) for n in expected]


def check_joint_array(msg: JointState, expected: list[str], field: str,
                      now_ns: int | None, max_age_ns: int = DEFAULT_MAX_AGE_NS) -> Checked:
    """The `field` values of `msg` in `expected` order, or None with a reason code and text."""
    names = list(msg.name)
    order = _names_order(names, expected)
    if order is None:
        return None, "names", f"joint names {names} are not {expected}"
    values = np.asarray(getattr(msg, field), dtype=float)
    if values.shape != (len(names),):
        return None, "length", f"{field} has {values.size} values for {len(names)} joints"
    if not np.isfinite(values).all():
        return None, "nonfinite", f"{field} is not finite: {values.tolist()}"
    code, why = check_stamp(stamp_to_ns(msg.header.stamp), now_ns, max_age_ns)
    if code:
        return None, code, why
    return values[order], "", ""


def check_joint_state(msg: JointState, expected: list[str], now_ns: int | None,
                      max_age_ns: int = DEFAULT_MAX_AGE_NS) -> Checked:
    """(q, q̇) of a /joint_states message in `expected` order, or None with the reason."""
    q, code, why = check_joint_array(msg, expected, "position", now_ns, max_age_ns)
    if q is None:
        return None, code, why
    qd, code, why = check_joint_array(msg, expected, "velocity", now_ns, max_age_ns)
    if qd is None:
        return None, code, why
    return (q, qd), "", ""


@dataclass(frozen=True)
class EncoderArrays:
    """An EncoderState's arrays in the robot's joint order; last_transition in seconds."""

    counts: np.ndarray
    last_transition: np.ndarray
    last_direction: np.ndarray


def check_encoders(msg: EncoderState, expected: list[str], resolution, now_ns: int | None,
                   max_age_ns: int = DEFAULT_MAX_AGE_NS) -> Checked:
    """The arrays of an /encoders message in `expected` order, or None with the reason."""
    names = list(msg.name)
    order = _names_order(names, expected)
    if order is None:
        return None, "names", f"joint names {names} are not {expected}"
    n = len(expected)
    if not (len(msg.count) == len(msg.last_transition) == len(msg.last_direction)
            == len(msg.resolution) == n):
        return None, "length", "array lengths do not match the joint count"
    res = np.asarray(msg.resolution, dtype=float)[order]
    if not (np.isfinite(res).all() and math.isfinite(msg.transition_clock_period)):
        return None, "nonfinite", f"resolution {res.tolist()} or clock period is not finite"
    # exactly the robot's (what the simulator sends) or within rounding of it
    if not (np.array_equal(res, resolution)
            or np.allclose(res, resolution, rtol=MODEL_TOLERANCE, atol=0.0)):
        return None, "resolution", f"resolution {res.tolist()} is not the robot's"
    direction = np.asarray(msg.last_direction, dtype=int)[order]
    if not set(direction.tolist()) <= {-1, 0, 1}:
        return None, "direction", f"last_direction {direction.tolist()} not in -1, 0, 1"
    stamp_ns = stamp_to_ns(msg.header.stamp)
    code, why = check_stamp(stamp_ns, now_ns, max_age_ns)
    if code:
        return None, code, why
    last = np.array([stamp_to_ns(t) for t in msg.last_transition], dtype=np.int64)[order]
    if np.any(last > stamp_ns):
        return None, "future", "a transition is stamped after the measurement"
    return EncoderArrays(np.asarray(msg.count, dtype=np.int64)[order], last / NS, direction), \
        "", ""


def check_reference(msg: ReferenceTrajectory, model: RobotModel, now_ns: int | None,
                    max_age_ns: int = REFERENCE_MAX_AGE_NS) -> Checked:
    """(Reference, start_ns) of a /reference message, or None with the reason."""
    if msg.maneuver not in MANEUVERS:
        return None, "content", f"unknown manoeuvre {msg.maneuver[:40]!r}"
    if (tuple(msg.joint_names) != tuple(model.joint_names)
            or tuple(msg.effort_joint_names) != tuple(model.actuated_names)):
        return None, "names", f"joint names {list(msg.joint_names)} / " \
                              f"{list(msg.effort_joint_names)} are not the robot's"
    # s_c is NaN for a hold (no swing): it is only reported, never used.
    numbers = (msg.sample_period, msg.duration, msg.radius, msg.l_h, msg.g, *msg.t_c)
    if not all(np.isfinite(numbers)):
        return None, "nonfinite", "a scalar of the reference is not finite"
    try:
        ref, start_ns = msg_to_reference(msg)
    except ValueError as err:
        return None, "length", str(err)
    code, why = _reference_content(ref, model)
    if code:
        return None, code, why
    code, why = check_stamp(stamp_to_ns(msg.header.stamp), now_ns, max_age_ns)
    if code:
        return None, code, why
    if now_ns is not None and start_ns < now_ns - CLOCK_TOLERANCE_NS:
        return None, "past", (f"the manoeuvre starts at {start_ns / NS:.3f} s, before it "
                              f"arrived (now {now_ns / NS:.3f} s)")
    return (ref, start_ns), "", ""


def _reference_content(ref: Reference, model: RobotModel) -> tuple[str, str]:
    """(code, why) if this robot cannot follow `ref`, else ("", "")."""
    arrays = [ref.t, ref.s_r_dot, ref.effort, ref.q, ref.q_d1, ref.q_d2,
              ref.h, ref.h_d1, ref.h_d2, ref.h_d3, ref.h_d4, ref.u, ref.u_d1, ref.s,
              ref.v_s, ref.a_s]
    if not all(np.all(np.isfinite(a)) for a in arrays):
        return "nonfinite", "the reference has values that are not finite"
    if len(ref.t) < 2 or not ref.sample_period > 0.0:
        return "content", f"the reference has {len(ref.t)} samples every {ref.sample_period} s"
    if ref.t[0] != 0.0 or not np.allclose(np.diff(ref.t), ref.sample_period, rtol=1e-6):
        return "content", "the reference's times are not a uniform grid from 0"
    for name, value, own in (("g", ref.g, model.g), ("l_H", ref.l_h, model.l_h)):
        if abs(value - own) > MODEL_TOLERANCE * own:
            return "content", f"the reference's {name} = {value} is not the robot's {own}"
    if not np.allclose(np.linalg.norm(ref.u, axis=1), 1.0, atol=1e-6):
        return "content", "the reference's pendulum direction u is not a unit vector"
    q = ref.q[:, :len(model.actuated_names)]
    if np.any(q < model.position_lower - MODEL_TOLERANCE) or \
            np.any(q > model.position_upper + MODEL_TOLERANCE):
        return "content", "the reference's joint angles leave the joint limits"
    if np.any(np.abs(ref.effort) > model.effort_limit + MODEL_TOLERANCE):
        return "content", "the reference's torques exceed the effort limits"
    return "", ""


class InputGuard:
    """Checks one input topic of a node; counts and logs what it rejects.

    `check(msg, now_ns)` is one of the functions above (bound to the node's names).
    """

    def __init__(self, node: Node, topic: str, check: Callable[[Any, int | None], Checked]):
        self.node = node
        self.topic = topic
        self._check = check
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self._next_log = 0.0
        self._logged_total = 0

    def check(self, msg, now_ns: int | None):
        """The message's values, or None (counted and logged) if it must not be used."""
        values, code, why = self._check(msg, now_ns)
        if values is None:
            self.reject(code, why)
            return None
        self.accepted += 1
        return values

    def reject(self, code: str, why: str) -> None:
        """Count and log a message the node will not use (its own checks included).

        The log is throttled here, not by rclpy: its throttling runs after it has
        located the caller on disk, which under a flood of bad messages costs the node
        most of its time.
        """
        self.rejected[code] += 1
        now = time.monotonic()
        if now >= self._next_log:
            self._next_log = now + LOG_INTERVAL
            total = self.rejected_total
            self.node.get_logger().error(
                f"rejected a message on {self.topic}: {why} ({total - self._logged_total} "
                f"rejected since the last report)")
            self._logged_total = total

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


def rejection_counts(*guards: InputGuard) -> dict[str, int]:
    """{"topic code": count} over `guards`, for the diagnostics."""
    out: Counter[str] = Counter()
    for guard in guards:
        for code, count in guard.rejected.items():
            out[f"{guard.topic} {code}"] += count
    return dict(out)
