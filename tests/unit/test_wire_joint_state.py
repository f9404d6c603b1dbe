"""wire/joint_state.py: the in-place JointState bytes agree with rclpy's serialization."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from twokpi.nodes.convert import joint_state
from twokpi.wire.joint_state import JointStateWire

NAMES = ["theta1", "theta2", "theta3", "phi1", "phi2"]
HOSTILE = [0.0, -0.0, 1e-310, -math.inf, math.inf, math.nan, 1.7976931348623157e308, -3.25]
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 1_234_567_890_123, 2**31 * 10**9 - 1]


def _msg(names, stamp_ns, frame_id="derivator", **arrays) -> JointState:
    return joint_state(names, stamp_ns, frame_id=frame_id, **arrays)


def _same(a, b) -> bool:
    """Equal bit for bit (NaN equals NaN, -0.0 is not 0.0)."""
    return np.asarray(a, float).tobytes() == np.asarray(b, float).tobytes()


@pytest.mark.parametrize("stamp_ns", STAMPS)
def test_written_bytes_deserialize_to_the_values_written(stamp_ns):
    wire = JointStateWire(NAMES, ("position", "velocity"), "derivator")
    q, qd = np.array(HOSTILE[:5]), np.array(HOSTILE[3:])
    msg = deserialize_message(wire.write(stamp_ns, position=q, velocity=qd), JointState)
    assert (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) == stamp_ns
    assert msg.header.frame_id == "derivator" and list(msg.name) == NAMES
    assert _same(msg.position, q) and _same(msg.velocity, qd) and len(msg.effort) == 0


@pytest.mark.parametrize("frame_id", ["", "joint_controller"])
@pytest.mark.parametrize("fields", [("effort",), ("velocity",), ("position", "velocity"),
                                    ("position", "velocity", "effort")])
def test_rclpy_serialized_messages_of_the_shape_are_read_in_place(fields, frame_id):
    names = NAMES[:3]
    wire = JointStateWire(names, fields, frame_id)
    values = {f: np.array(HOSTILE[i:i + 3]) for i, f in enumerate(fields)}
    for stamp_ns in STAMPS:
        got = wire.read(serialize_message(_msg(names, stamp_ns, frame_id, **values)))
        assert got is not None and got[0] == stamp_ns
        assert all(_same(a, values[f]) for a, f in zip(got[1], fields))


def test_a_written_message_reads_back_the_same():
    wire = JointStateWire(NAMES, ("position", "velocity"), "derivator")
    q, qd = np.arange(5.0) / 7, -np.arange(5.0) / 3
    stamp_ns, (q2, qd2) = wire.read(wire.write(48_000_000, position=q, velocity=qd))
    assert stamp_ns == 48_000_000 and _same(q, q2) and _same(qd, qd2)


@pytest.mark.parametrize("case", [
    dict(names=NAMES[::-1]),                                   # another joint order
    dict(names=NAMES[:4]),                                     # a joint missing
    dict(names=NAMES + ["extra"]),                             # a joint too many
    dict(names=["theta1", "theta2", "theta3", "phi1", "phi3"]),  # a wrong name
    dict(frame_id="rogue"),                                    # another frame_id
    dict(frame_id=""),
    dict(position=[1.0] * 4),                                  # wrong lengths
    dict(velocity=[]),
    dict(position=[1.0] * 6),
    dict(effort=[0.0] * 5),                                    # a field the shape leaves empty
], ids=lambda c: ",".join(f"{k}={len(v) if isinstance(v, list) else v}" for k, v in c.items()))
def test_messages_of_another_shape_are_not_read_in_place(case):
    wire = JointStateWire(NAMES, ("position", "velocity"), "derivator")
    arrays = dict(position=[0.1] * 5, velocity=[0.2] * 5)
    names = case.pop("names", NAMES)
    frame_id = case.pop("frame_id", "derivator")
    arrays.update(case)
    assert wire.read(serialize_message(_msg(names, 12_000_000, frame_id, **arrays))) is None


def test_truncated_bytes_are_not_read():
    wire = JointStateWire(NAMES, ("position", "velocity"), "derivator")
    data = wire.write(12_000_000, position=np.zeros(5), velocity=np.zeros(5))
    assert wire.read(data) is not None
    assert wire.read(data[:-1]) is None and wire.read(b"") is None


def test_an_unknown_field_is_refused():
    with pytest.raises(ValueError, match="not JointState fields"):
        JointStateWire(NAMES, ("positions",))
