"""sensor_msgs/JointState as CDR bytes, for a fixed joint list, frame_id and set of fields.

The layout (wire/cdr.py): header (stamp, frame_id), name[], then position[], velocity[]
and effort[], each float64 array either one value per joint or empty.
"""

from __future__ import annotations

import struct

import numpy as np

from twokpi.wire.cdr import Layout, read_stamp, write_stamp

FIELDS = ("position", "velocity", "effort")


class JointStateWire:
    """The shape of one stream's JointState: `write` fills it, `read` takes it back."""

    def __init__(self, names, fields, frame_id: str = ""):
        unknown = set(fields) - set(FIELDS)
        if unknown:
            raise ValueError(f"not JointState fields: {sorted(unknown)}")
        self.names = tuple(names)
        self.fields = tuple(fields)
        self.frame_id = frame_id
        n = len(self.names)
        layout = Layout()
        self._stamp = layout.stamp()
        layout.string(frame_id)
        layout.strings(self.names)
        offsets = {f: layout.array("<f8", np.zeros(n if f in self.fields else 0), fixed=False)
                   for f in FIELDS}
        self.layout = layout
        self._values = struct.Struct(f"<{n}d")
        self._offsets = tuple(offsets[f] for f in self.fields)
        self._buffer = bytearray(layout.template)
        self._views = {f: np.frombuffer(self._buffer, "<f8", n, offsets[f]) for f in self.fields}

    def write(self, stamp_ns: int, **values) -> bytes:
        """The message's bytes for this instant; a field not given keeps its last values."""
        write_stamp(self._buffer, self._stamp, stamp_ns)
        for field, v in values.items():
            self._views[field][:] = v
        return bytes(self._buffer)

    def read(self, data: bytes) -> tuple[int, tuple[np.ndarray, ...]] | None:
        """(stamp in ns, the arrays of `fields`) of a message of this shape, else None."""
        if not self.layout.matches(data):
            return None
        unpack = self._values.unpack_from
        return read_stamp(data, self._stamp), tuple(
            np.array(unpack(data, offset)) for offset in self._offsets)
