"""Plain CDR, the bytes a ROS 2 message travels as, laid out once per fixed message shape.

rmw_fastrtps serializes ROS 2 messages as XCDR1, little endian: a 4-byte encapsulation
header (0x00 0x01 0x00 0x00), then the fields in order, each primitive aligned to its own
size (8 at most) counted from the end of that header; a string is its length (with the
NUL) as uint32, its bytes and a NUL; a sequence its element count as uint32, then the
elements. Padding bytes carry whatever the writer's buffer held, and rclpy's own
serialization may end with a few bytes of slack: neither means anything.

A `Layout` is one message shape (fixed names, frame_id, array lengths): where each
value sits, and which bytes every message of that shape shares. A writer fills the
values of a template and publishes the bytes; a reader takes a message whose shared
bytes are the template's and reads the values in place. Anything else is not of the
shape: the caller falls back to a full deserialization (nodes/rawio.py).
"""

from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR_LE, no options
_HEADER = len(ENCAPSULATION)
NS = 1_000_000_000
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec


class Layout:
    """Builds a message shape field by field, recording what is fixed and what varies."""

    def __init__(self):
        self.template = bytearray(ENCAPSULATION)
        self._fixed: list[list[int]] = [[0, _HEADER]]  # [start, end) of shared bytes
        self._mask: tuple[int, int, int] | None = None  # (size, template, mask) as integers

    @property
    def size(self) -> int:
        return len(self.template)

    def _align(self, n: int) -> None:
        self.template += b"\0" * ((-(len(self.template) - _HEADER)) % n)

    def _append(self, data: bytes, fixed: bool) -> int:
        at = len(self.template)
        self.template += data
        if fixed:
            if self._fixed and self._fixed[-1][1] == at:
                self._fixed[-1][1] = at + len(data)
            else:
                self._fixed.append([at, at + len(data)])
        return at

    def stamp(self) -> int:
        """A builtin_interfaces/Time that varies; its offset."""
        self._align(4)
        return self._append(b"\0" * 8, fixed=False)

    def stamps(self, count: int) -> int:
        """A sequence of `count` Time values that vary; the offset of the first."""
        self.uint32(count)
        return self._append(b"\0" * (8 * count), fixed=False)

    def uint32(self, value: int) -> None:
        self._align(4)
        self._append(struct.pack("<I", value), fixed=True)

    def string(self, text: str) -> None:
        data = text.encode() + b"\0"
        self.uint32(len(data))
        self._append(data, fixed=True)

    def strings(self, texts) -> None:
        texts = list(texts)
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def array(self, dtype: str, values, fixed: bool) -> int:
        """A sequence of numbers (numpy dtype, little endian); the offset of the first."""
        values = np.asarray(values, dtype=dtype)
        self.uint32(values.size)
        if values.size:
            self._align(values.dtype.itemsize)
        return self._append(values.tobytes(), fixed=fixed)

    def scalar(self, dtype: str, value, fixed: bool) -> int:
        item = np.asarray(value, dtype=dtype)
        self._align(item.dtype.itemsize)
        return self._append(item.tobytes(), fixed=fixed)

    def matches(self, data: bytes) -> bool:
        """Whether `data` is a message of this shape (its shared bytes are the template's)."""
        size = len(self.template)
        if len(data) < size:
            return False
        if self._mask is None or self._mask[0] != size:
            self._mask = (size, *self._as_ints())
        _, template, mask = self._mask
        # One comparison of whole numbers: a loop over the fixed spans costs several times more.
        return (int.from_bytes(data[:size], "little") ^ template) & mask == 0

    def _as_ints(self) -> tuple[int, int]:
        mask = bytearray(len(self.template))
        for a, b in self._fixed:
            mask[a:b] = b"\xff" * (b - a)
        return int.from_bytes(self.template, "little"), int.from_bytes(mask, "little")


def read_stamp(data, offset: int) -> int:
    sec, nanosec = _STAMP.unpack_from(data, offset)
    return sec * NS + nanosec


def write_stamp(buffer: bytearray, offset: int, stamp_ns: int) -> None:
    _STAMP.pack_into(buffer, offset, *divmod(stamp_ns, NS))
