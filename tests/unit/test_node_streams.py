"""nodes/streams.py: a raw input takes exactly what the message-object checks take.

Each message, ordinary or hostile, goes both ways: as an object through the guard's
check (nodes/validation.py, the reference), and as rclpy's serialized bytes through the
RawInput. Both must agree on the values (bit for bit), the stamp and the rejection code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import joint_state, stamp_to_ns
from twokpi.nodes.streams import (
    RawInput,
    encoder_arrays,
    encoder_wire,
    joint_arrays,
    joint_wire,
)
from twokpi.nodes.validation import InputGuard, check_encoders, check_joint_array, check_joint_state
from twokpi_interfaces.msg import EncoderState

MODEL = load_robot_model()
ALL, ARM = list(MODEL.joint_names), list(MODEL.actuated_names)
NOW = 10_000_000_000
GRID = 12_000_000


def _js(names, stamp_ns, frame_id, **arrays) -> JointState:
    return joint_state(names, stamp_ns, frame_id=frame_id, **arrays)


@pytest.fixture
def node(ros_context):
    from rclpy.node import Node

    node = Node("streams_test", context=ros_context)
    yield node
    node.destroy_node()


def _both(node, topic, check, accept, msg_type, msg):
    """(values, stamp, rejected codes) by the object check and by the raw input."""
    reference, raw = InputGuard(node, topic, check), InputGuard(node, topic, check)
    values = reference.check(msg, NOW)
    taken = RawInput(raw, msg_type, accept).take(serialize_message(msg), NOW)
    return ((values, stamp_to_ns(msg.header.stamp) if values is not None else None,
             dict(reference.rejected), reference.accepted),
            (None if taken is None else taken[1], None if taken is None else taken[0],
             dict(raw.rejected), raw.accepted))


def _bits(values):
    if values is None:
        return None
    if isinstance(values, tuple):
        return tuple(_bits(v) for v in values)
    if hasattr(values, "counts"):
        return (values.counts.tobytes(), values.last_transition.tobytes(),
                values.last_direction.tobytes())
    return np.asarray(values).tobytes()


def _agree(a, b):
    assert _bits(a[0]) == _bits(b[0])
    assert a[1:] == b[1:]


STATE_CASES = {
    "ordinary": dict(position=[0.1, 0.2, -0.3, 0.01, 0.0], velocity=[1.0, -2.0, 0.5, 0.0, -0.0]),
    "nan": dict(position=[0.1, math.nan, 0, 0, 0], velocity=[0.0] * 5),
    "+inf": dict(position=[0.0] * 5, velocity=[0, 0, math.inf, 0, 0]),
    "-inf": dict(position=[-math.inf] + [0.0] * 4, velocity=[0.0] * 5),
    "empty velocity": dict(position=[0.0] * 5, velocity=[]),
    "short position": dict(position=[0.0] * 4, velocity=[0.0] * 5),
    "long velocity": dict(position=[0.0] * 5, velocity=[0.0] * 6),
    "effort too": dict(position=[0.0] * 5, velocity=[0.0] * 5, effort=[1.0] * 5),
}


@pytest.mark.parametrize("stamp_ns", [NOW, NOW + 30_000_000, NOW - 2_000_000_000, 0])
@pytest.mark.parametrize("names", [ALL, ALL[::-1], ALL[:4], ALL[:4] + ["wrong"]], ids=str)
@pytest.mark.parametrize("frame_id", ["", "derivator"])
@pytest.mark.parametrize("case", list(STATE_CASES))
def test_joint_states(node, case, frame_id, names, stamp_ns):
    arrays = dict(STATE_CASES[case])
    if names is not ALL:
        arrays = {k: list(v)[: len(names)] + [0.5] * (len(names) - len(v)) for k, v in
                  arrays.items()}
    msg = _js(names, stamp_ns, frame_id, **arrays)
    _agree(*_both(node, "/joint_states", lambda m, now: check_joint_state(m, ALL, now),
                  joint_arrays(joint_wire("/joint_states", MODEL)), JointState, msg))


@pytest.mark.parametrize("stamp_ns", [NOW - GRID, NOW - GRID + 4_000_000, NOW + 24_000_000])
@pytest.mark.parametrize("velocity", [[1.0, -1.0, 0.5], [math.nan, 0, 0], [0.0, 0.0], []],
                         ids=str)
@pytest.mark.parametrize("frame_id", ["", "pendulum_controller"])
def test_setpoints_with_the_grid(node, frame_id, velocity, stamp_ns):
    def check(m, now):  # the joint controller's: on the grid, else "grid"
        values, code, why = check_joint_array(m, ARM, "velocity", now)
        if values is not None and stamp_to_ns(m.header.stamp) % GRID:
            return None, "grid", "off the grid"
        return values, code, why
    msg = _js(ARM, stamp_ns, frame_id, velocity=velocity)
    _agree(*_both(node, "/joint_velocity_setpoint", check,
                  joint_arrays(joint_wire("/joint_velocity_setpoint", MODEL), grid_ns=GRID),
                  JointState, msg))


@pytest.mark.parametrize("effort", [[1.0, -2.0, 3.0], [0, math.inf, 0]], ids=str)
@pytest.mark.parametrize("frame_id", ["", "joint_controller"])
def test_efforts(node, frame_id, effort):
    msg = _js(ARM, NOW, frame_id, effort=effort)
    _agree(*_both(node, "/joint_efforts", lambda m, now: check_joint_array(m, ARM, "effort", now),
                  joint_arrays(joint_wire("/joint_efforts", MODEL)), JointState, msg))


def _enc(stamp_ns, last_ns, directions, names=ALL, resolution=None, frame_id=""):
    msg = EncoderState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.count = list(range(len(names)))
    msg.resolution = [float(r) for r in (MODEL.encoder_resolution if resolution is None
                                         else resolution)][: len(names)]
    msg.last_transition = [Time(sec=t // 10**9, nanosec=t % 10**9) for t in last_ns]
    msg.last_direction = directions
    msg.transition_clock_period = float(MODEL.transition_clock)
    return msg


RES = [float(r) for r in MODEL.encoder_resolution]


@pytest.mark.parametrize("msg", [
    _enc(NOW, [NOW - 800, 0, 5, NOW, 1], [1, -1, 0, 1, -1]),
    _enc(NOW, [NOW + 800, 0, 0, 0, 0], [1, 0, 0, 0, 0]),                 # after the stamp
    _enc(NOW, [0] * 5, [2, 0, 0, 0, 0]),                                 # bad direction
    _enc(NOW + 25_000_000, [0] * 5, [0] * 5),                           # future
    _enc(NOW, [0] * 5, [0] * 5, names=ALL[::-1]),                        # another order
    _enc(NOW, [0] * 4, [0] * 4, names=ALL[:4]),
    _enc(NOW, [0] * 5, [0] * 5, resolution=[r * (1 + 1e-12) for r in RES]),  # rounding
    _enc(NOW, [0] * 5, [0] * 5, resolution=[r * 2 for r in RES]),
    _enc(NOW, [0] * 5, [0] * 5, frame_id="derivator"),
], ids=range(9))
def test_encoders(node, msg):
    _agree(*_both(node, "/encoders",
                  lambda m, now: check_encoders(m, ALL, MODEL.encoder_resolution, now),
                  encoder_arrays(encoder_wire(MODEL)), EncoderState, msg))


def test_undecodable_bytes_are_rejected_as_content(node):
    guard = InputGuard(node, "/joint_states", lambda m, now: check_joint_state(m, ALL, now))
    raw = RawInput(guard, JointState, joint_arrays(joint_wire("/joint_states", MODEL)))
    assert raw.take(b"\x00\x01\x00\x00\xff\xff", NOW) is None
    assert dict(guard.rejected) == {"content": 1}


def test_the_streams_own_messages_are_taken_in_place_without_deserializing():
    """The fast path is what the chain runs on: its own messages must take it."""
    states = joint_wire("/joint_states", MODEL)
    data = states.write(NOW, position=np.zeros(5), velocity=np.ones(5))
    assert joint_arrays(states)(data, NOW)[0] == NOW
    setpoints = joint_wire("/joint_velocity_setpoint", MODEL)
    assert joint_arrays(setpoints, grid_ns=GRID)(
        setpoints.write(GRID * 800, velocity=np.ones(3)), NOW) is not None
    encoders = encoder_wire(MODEL)
    data = encoders.write(NOW, [1, 2, 3, 4, 5], [NOW - 800, 0, 0, 0, 0], [1, 0, 0, 0, 0])
    assert encoder_arrays(encoders)(data, NOW)[1].counts.tolist() == [1, 2, 3, 4, 5]
