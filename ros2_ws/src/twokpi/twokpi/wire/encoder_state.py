"""twokpi_interfaces/EncoderState as CDR bytes, for one robot's joints and resolutions.

The layout (wire/cdr.py): header (stamp, frame_id), name[], count (int64[]),
resolution (float64[], the robot's: fixed), last_transition (Time[]), last_direction
(int8[]), transition_clock_period (float64, the robot's: fixed).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from twokpi.wire.cdr import NS, Layout, read_stamp, write_stamp

_TIME = np.dtype([("sec", "<i4"), ("nanosec", "<u4")])  # builtin_interfaces/Time


@dataclass(frozen=True)
class EncoderReading:
    """One message's values in its joint order; last_transition in integer ns."""

    stamp_ns: int
    counts: np.ndarray          # int64
    last_transition_ns: np.ndarray  # int64
    last_direction: np.ndarray  # int64


class EncoderStateWire:
    """The shape of the robot's /encoders: `write` fills it, `read` takes it back."""

    def __init__(self, names, resolution, transition_clock_period: float, frame_id: str = ""):
        self.names = tuple(names)
        n = self._n = len(self.names)
        layout = Layout()
        self._stamp = layout.stamp()
        layout.string(frame_id)
        layout.strings(self.names)
        self._counts = layout.array("<i8", np.zeros(n), fixed=False)
        layout.array("<f8", resolution, fixed=True)
        self._transitions = layout.stamps(n)
        self._directions = layout.array("<i1", np.zeros(n), fixed=False)
        layout.scalar("<f8", transition_clock_period, fixed=True)
        self.layout = layout
        self._read = (struct.Struct(f"<{n}q"), struct.Struct("<" + "iI" * n),
                      struct.Struct(f"<{n}b"))
        self._buffer = bytearray(layout.template)
        self._views = (np.frombuffer(self._buffer, "<i8", n, self._counts),
                       np.frombuffer(self._buffer, _TIME, n, self._transitions),
                       np.frombuffer(self._buffer, "<i1", n, self._directions))

    def write(self, stamp_ns: int, counts, last_transition_ns, last_direction) -> bytes:
        write_stamp(self._buffer, self._stamp, stamp_ns)
        view_counts, view_times, view_directions = self._views
        view_counts[:] = counts
        sec, nanosec = np.divmod(np.asarray(last_transition_ns, dtype=np.int64), NS)
        view_times["sec"] = sec
        view_times["nanosec"] = nanosec
        view_directions[:] = last_direction
        return bytes(self._buffer)

    def read(self, data: bytes) -> EncoderReading | None:
        """The values of a message of this shape (names, resolutions, clock), else None."""
        if not self.layout.matches(data):
            return None
        counts, times, directions = self._read
        t = times.unpack_from(data, self._transitions)
        return EncoderReading(
            read_stamp(data, self._stamp),
            np.array(counts.unpack_from(data, self._counts), dtype=np.int64),
            np.array([sec * NS + nanosec for sec, nanosec in zip(t[0::2], t[1::2])],
                     dtype=np.int64),
            np.array(directions.unpack_from(data, self._directions), dtype=np.int64))

    def directions_valid(self, data: bytes) -> bool:
        """Every last_direction of a message of this shape is −1, 0 or +1."""
        start = self._directions
        return not data[start:start + self._n].translate(None, b"\x00\x01\xff")
