"""The control chain's periodic streams as serialized CDR: their shapes and raw inputs.

/encoders, /joint_states, /joint_velocity_setpoint, /joint_efforts (and the simulator's
/ground_truth/joint_states) have one fixed shape each: the robot's joint names, the
an empty frame_id, the same fields filled every instant. Their publishers write that
shape's bytes in place (wire/) and publish them, their subscribers are raw and read the
values in place: no Python message object per instant, which costs four times what the
bytes cost (docs/performance.md).

A `RawInput` keeps every check of nodes/validation.py: a message of the stream's own
shape whose values pass the same checks is taken in place; any other (another joint
order, other lengths, a value or stamp a check refuses) is deserialized and judged by
the guard's full check, which gives the same answer the object path gives, reason and
count included. Before either, its topic's publishers are checked to be exactly the
stream's sender (nodes/senders.py). The streams' frame_id is empty, as
robot_state_publisher's inputs have it: joint values refer to no frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from twokpi.core.model import RobotModel
from twokpi.nodes.convert import NS, stamp_to_ns
from twokpi.nodes.senders import SenderCheck
from twokpi.nodes.validation import (
    DEFAULT_MAX_AGE_NS,
    SENDERS,
    EncoderArrays,
    InputGuard,
    check_stamp,
)
from twokpi.wire.encoder_state import EncoderStateWire
from twokpi.wire.joint_state import JointStateWire

#: topic → (the joints it carries: "all" or "actuated", the fields filled)
JOINT_STREAMS = {
    "/joint_states": ("all", ("position", "velocity")),
    "/joint_velocity_setpoint": ("actuated", ("velocity",)),
    "/joint_efforts": ("actuated", ("effort",)),
    "/ground_truth/joint_states": ("all", ("position", "velocity")),
}

Accept = Callable[[bytes, "int | None"], "tuple[int, Any] | None"]


def joint_wire(topic: str, model: RobotModel) -> JointStateWire:
    """The shape of a JointState stream of the chain, the same at both ends."""
    joints, fields = JOINT_STREAMS[topic]
    names = model.joint_names if joints == "all" else model.actuated_names
    return JointStateWire(names, fields)


def encoder_wire(model: RobotModel) -> EncoderStateWire:
    """The shape of /encoders: the robot's joints, resolutions and transition clock."""
    return EncoderStateWire(model.joint_names, np.asarray(model.encoder_resolution, float),
                            float(model.transition_clock))


def joint_arrays(wire: JointStateWire, grid_ns: int = 0,
                 max_age_ns: int = DEFAULT_MAX_AGE_NS) -> Accept:
    """(stamp, the arrays of the wire's fields, or the one array) of a message that
    validation.check_joint_array would take field by field (and on the `grid_ns` grid)."""
    single = len(wire.fields) == 1

    def accept(data: bytes, now_ns: int | None):
        got = wire.read(data)
        if got is None:
            return None
        stamp_ns, arrays = got
        if grid_ns and stamp_ns % grid_ns:
            return None
        # a sum is finite only if every value is (a finite sum that overflows goes the full way)
        if not all(math.isfinite(a.sum()) for a in arrays):
            return None
        if check_stamp(stamp_ns, now_ns, max_age_ns)[0]:
            return None
        return stamp_ns, arrays[0] if single else arrays
    return accept


def encoder_arrays(wire: EncoderStateWire, max_age_ns: int = DEFAULT_MAX_AGE_NS) -> Accept:
    """(stamp, EncoderArrays) of a message that validation.check_encoders would take."""
    def accept(data: bytes, now_ns: int | None):
        reading = wire.read(data)
        if reading is None:
            return None
        if check_stamp(reading.stamp_ns, now_ns, max_age_ns)[0]:
            return None
        if not wire.directions_valid(data) or reading.last_transition_ns.max() > reading.stamp_ns:
            return None
        return reading.stamp_ns, EncoderArrays(reading.counts, reading.last_transition_ns / NS,
                                               reading.last_direction)
    return accept


class RawInput:
    """One input topic taken as bytes: from its sender only (`senders`, on the topics of
    SENDERS), in place when it is the stream's shape, else deserialized and checked in
    full by `guard` (which counts and logs what it rejects)."""

    def __init__(self, guard: InputGuard, msg_type, accept: Accept,
                 senders: SenderCheck | None = None):
        self.guard = guard
        self.msg_type = msg_type
        self.accept = accept
        self.senders = senders
        self.sub = None

    def take(self, data: bytes, now_ns: int | None) -> tuple[int, Any] | None:
        """(stamp in ns, the checked values) of a message to use, else None."""
        if self.senders is not None:
            verdict = self.senders.check()
            if verdict.code == "unconfirmed":
                return None
            if verdict.code:
                self.guard.reject(verdict.code, verdict.why)
                return None
        taken = self.accept(data, now_ns)
        if taken is not None:
            self.guard.accepted += 1
            return taken
        try:
            msg = deserialize_message(data, self.msg_type)
        except Exception as err:  # noqa: BLE001 - whatever the type support raises
            self.guard.reject("content", f"not a {self.msg_type.__name__}: {err}")
            return None
        values = self.guard.check(msg, now_ns)
        return None if values is None else (stamp_to_ns(msg.header.stamp), values)


def raw_input(node, msg_type, topic: str, guard: InputGuard, accept: Accept,
              callback: Callable[[bytes], None], qos) -> RawInput:
    """A raw subscription of `topic` calling `callback` with each sample's bytes, and the
    RawInput that takes them (its `sub`); on a topic of SENDERS, from the sender only."""
    senders = SenderCheck(node, topic) if topic in SENDERS else None
    raw = RawInput(guard, msg_type, accept, senders)
    raw.sub = node.create_subscription(
        msg_type, topic, callback, qos, raw=True,
        event_callbacks=senders.event_callbacks() if senders else None)
    if senders is not None:
        senders.attach(raw.sub)
    return raw
