"""wire/encoder_state.py: the in-place EncoderState bytes agree with rclpy's serialization."""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from twokpi.wire.encoder_state import EncoderStateWire
from twokpi_interfaces.msg import EncoderState

NAMES = ["theta1", "theta2", "theta3", "phi1", "phi2"]
RESOLUTION = [2 * np.pi / 20000] * 3 + [2 * np.pi / 4096] * 2
CLOCK = 8e-7


def _msg(stamp_ns, counts, last_ns, directions, names=NAMES, resolution=RESOLUTION,
         clock=CLOCK, frame_id="sim") -> EncoderState:
    msg = EncoderState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.count = [int(c) for c in counts]
    msg.resolution = [float(r) for r in resolution]
    msg.last_transition = [Time(sec=t // 10**9, nanosec=t % 10**9) for t in last_ns]
    msg.last_direction = [int(d) for d in directions]
    msg.transition_clock_period = clock
    return msg


def _wire() -> EncoderStateWire:
    return EncoderStateWire(NAMES, RESOLUTION, CLOCK, "sim")


CASES = [
    (0, [0] * 5, [0] * 5, [0] * 5),
    (4_000_000, [1, -1, 2**40, -(2**62), 7], [3_999_200, 0, 1, 999_999_999, 4_000_000],
     [1, -1, 1, -1, 0]),
    (1_234_567_890_123, [12, 0, -3, 5, 2**63 - 1], [1_234_567_890_000] * 5, [-1, 0, 1, 1, -1]),
]


@pytest.mark.parametrize("stamp_ns, counts, last_ns, directions", CASES)
def test_written_bytes_deserialize_to_the_values_written(stamp_ns, counts, last_ns, directions):
    msg = deserialize_message(_wire().write(stamp_ns, counts, last_ns, directions), EncoderState)
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp_ns
    assert msg.header.frame_id == "sim" and list(msg.name) == NAMES
    assert list(msg.count) == counts and list(msg.last_direction) == directions
    assert [t.sec * 10**9 + t.nanosec for t in msg.last_transition] == last_ns
    assert list(msg.resolution) == RESOLUTION and msg.transition_clock_period == CLOCK


@pytest.mark.parametrize("stamp_ns, counts, last_ns, directions", CASES)
def test_rclpy_serialized_messages_of_the_shape_are_read_in_place(stamp_ns, counts, last_ns,
                                                                  directions):
    reading = _wire().read(serialize_message(_msg(stamp_ns, counts, last_ns, directions)))
    assert reading is not None and reading.stamp_ns == stamp_ns
    assert reading.counts.tolist() == counts and reading.last_direction.tolist() == directions
    assert reading.last_transition_ns.tolist() == last_ns
    assert reading.counts.dtype == reading.last_transition_ns.dtype == np.int64


@pytest.mark.parametrize("case", [
    dict(names=NAMES[::-1]), dict(names=NAMES[:4]), dict(frame_id="rogue"),
    dict(resolution=RESOLUTION[:4] + [RESOLUTION[4] * (1 + 1e-12)]),   # not the robot's
    dict(resolution=[float("nan")] * 5), dict(clock=float("inf")), dict(clock=1e-6),
    dict(counts=[0] * 4), dict(last_ns=[0] * 6), dict(directions=[]),
], ids=str)
def test_messages_of_another_shape_are_not_read_in_place(case):
    values = dict(stamp_ns=4_000_000, counts=[0] * 5, last_ns=[0] * 5, directions=[0] * 5)
    values.update({k: case.pop(k) for k in list(case) if k in values})
    msg = _msg(values["stamp_ns"], values["counts"], values["last_ns"], values["directions"],
               **case)
    assert _wire().read(serialize_message(msg)) is None
