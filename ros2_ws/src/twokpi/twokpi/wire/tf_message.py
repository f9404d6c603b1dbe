"""tf2_msgs/TFMessage as CDR bytes, for a fixed list of parent → child frames.

The layout (wire/cdr.py): transforms[], each a geometry_msgs/TransformStamped: header
(stamp, frame_id = the parent), child_frame_id, then the transform's translation
(3 float64) and rotation (x, y, z, w: 4 float64).
"""

from __future__ import annotations

import numpy as np

from twokpi.wire.cdr import Layout, write_stamp


class TfMessageWire:
    """The shape of one TFMessage stream: `write` fills it for an instant."""

    def __init__(self, frames):
        self.frames = tuple(frames)  # (parent, child) of each transform, in order
        layout = Layout()
        layout.uint32(len(self.frames))
        self._stamps, self._poses = [], []
        for parent, child in self.frames:
            self._stamps.append(layout.stamp())
            layout.string(parent)
            layout.string(child)
            self._poses.append(layout.scalar("<f8", 0.0, fixed=False))
            for _ in range(6):
                layout.scalar("<f8", 0.0, fixed=False)
        self.layout = layout
        self._buffer = bytearray(layout.template)
        self._views = [np.frombuffer(self._buffer, "<f8", 7, offset) for offset in self._poses]

    def write(self, stamp_ns: int, translations, rotations) -> bytes:
        """The message for one instant: every transform stamped `stamp_ns`."""
        for stamp, view, xyz, xyzw in zip(self._stamps, self._views, translations, rotations):
            write_stamp(self._buffer, stamp, stamp_ns)
            view[:3] = xyz
            view[3:] = xyzw
        return bytes(self._buffer)
