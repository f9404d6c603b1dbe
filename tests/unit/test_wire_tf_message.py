"""wire/tf_message.py: the in-place TFMessage bytes agree with rclpy's deserialization."""

from __future__ import annotations

import numpy as np
from rclpy.serialization import deserialize_message
from tf2_msgs.msg import TFMessage
from twokpi.core.model import load_robot_model
from twokpi.core.tf_tree import TfTree
from twokpi.wire.tf_message import TfMessageWire


def test_written_bytes_deserialize_to_the_robots_moving_transforms():
    tree = TfTree(load_robot_model())
    q = np.array([0.3, 0.9, -1.7, 0.2, -0.4])
    moving = tree.moving_transforms(q)
    wire = TfMessageWire((t.parent, t.child) for t in moving)
    for stamp_ns in (0, 48_000_000, 1_234_567_890_123):
        data = wire.write(stamp_ns, [t.translation for t in moving], [t.rotation for t in moving])
        msg = deserialize_message(data, TFMessage)
        assert len(msg.transforms) == len(moving)
        for got, want in zip(msg.transforms, moving):
            assert got.header.stamp.sec * 10**9 + got.header.stamp.nanosec == stamp_ns
            assert (got.header.frame_id, got.child_frame_id) == (want.parent, want.child)
            t, r = got.transform.translation, got.transform.rotation
            assert [t.x, t.y, t.z] == want.translation.tolist()
            assert [r.x, r.y, r.z, r.w] == want.rotation.tolist()


def test_an_empty_tree_is_an_empty_message():
    data = TfMessageWire(()).write(5, [], [])
    assert len(deserialize_message(data, TFMessage).transforms) == 0
