"""Log times of messages taken in batches: the node clock's reading at their arrival."""

from __future__ import annotations

import struct

from twokpi.bag.stamping import ArrivalClock, Sample, clock_ns


def _clock_cdr(ns: int, little: bool = True) -> bytes:
    header = b"\x00\x01\x00\x00" if little else b"\x00\x00\x00\x00"
    return header + struct.pack("<iI" if little else ">iI", *divmod(ns, 10**9))


def _sample(topic: str, received: int, data: bytes = b"", record: bool = True) -> Sample:
    return Sample(topic, data, received, received - 5, 0, record)


def test_clock_cdr_in_either_byte_order():
    assert clock_ns(_clock_cdr(42_000_000_123)) == 42_000_000_123
    assert clock_ns(_clock_cdr(7_500_000_000, little=False)) == 7_500_000_000


def test_wall_time_log_time_is_the_arrival_stamp_in_arrival_order():
    stamped = ArrivalClock(sim_time=False).stamp(
        [_sample("/b", 30), _sample("/a", 10), _sample("/a", 20)], fallback=999)
    assert [(t, s.topic) for t, s in stamped] == [(10, "/a"), (20, "/a"), (30, "/b")]


def test_sim_time_log_time_is_the_last_clock_that_arrived_before():
    arrival = ArrivalClock(sim_time=True)
    batch = [_sample("/js", 5), _sample("/js", 15), _sample("/js", 25),
             _sample("/clock", 10, _clock_cdr(4_000_000), record=False),
             _sample("/clock", 20, _clock_cdr(8_000_000), record=False)]
    stamped = arrival.stamp(batch, fallback=0)
    assert [(t, s.topic) for t, s in stamped] == [
        (0, "/js"), (4_000_000, "/clock"), (4_000_000, "/js"), (8_000_000, "/clock"),
        (8_000_000, "/js")]
    # The clock carries over to the next batch.
    assert arrival.stamp([_sample("/js", 40)], fallback=0)[0][0] == 8_000_000
