"""The recorder node: raw subscriptions on the graph's topics into a rosbag2 MCAP bag.

Like `ros2 bag record`: it subscribes to the listed topics, or to every topic it
discovers (the graph is re-checked periodically), each with a QoS that matches all its
publishers (transient-local where they all offer it, so latched topics such as
/robot_description and /reference are received), takes the messages as serialized
bytes (no deserialization), stamps them with the node clock's receive time (sim time
under use_sim_time, as rosbag2 does) and the publisher's source time, and writes them
with `BagWriter`. A topic is subscribed once it has a publisher, because only then is
its offered QoS known.

The bag is written in place, as rosbag2 does: a file that is being recorded is
incomplete by nature, and what matters is the end. `close()` (called on Ctrl-C or
SIGTERM by the entry point) writes the summary and metadata; after a SIGKILL,
`twokpi-bag-recover` rebuilds them from the chunks already on disk (they are handed to
the OS as they fill, and at least every `flush_period` seconds).
"""

from __future__ import annotations

import re
import threading
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from twokpi.bag.errors import BagError
from twokpi.bag.mcap_writer import DEFAULT_CHUNK_SIZE, BagWriter, bag_dir_for
from twokpi.bag.qos import request_for_offers
from twokpi.nodes.bag_ros import from_rclpy, message_class, to_rclpy


#: Most messages taken in one callback (see `Recorder._callback_for`).
_MAX_DRAIN = 1000


def default_bag_name() -> str:
    """A timestamped bag name, as rosbag2's default (rosbag2_YYYY_MM_DD-HH_MM_SS)."""
    return time.strftime("twokpi_%Y_%m_%d-%H_%M_%S")


def _is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


class Recorder(Node):
    """Records topics to ``<output_root>/<name>/``; see the module docstring."""

    def __init__(self, *, name: str = "", output_root: str = "bags", topics: list[str] = (),
                 exclude: str = "", chunk_size: int = DEFAULT_CHUNK_SIZE, queue_depth: int = 100,
                 discovery_period: float = 0.5, progress_period: float = 5.0,
                 flush_period: float = 5.0, node_name: str = "recorder", **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        p = self._declare_all(name=name, output_root=output_root, topics=list(topics),
                              exclude=exclude, chunk_size=chunk_size, queue_depth=queue_depth,
                              discovery_period=discovery_period,
                              progress_period=progress_period, flush_period=flush_period)
        self._wanted = {t if t.startswith("/") else "/" + t for t in p["topics"]}
        try:
            self._exclude = re.compile(p["exclude"]) if p["exclude"] else None
        except re.error as exc:
            raise BagError(f"invalid exclude regex {p['exclude']!r}: {exc}") from None
        self._depth = p["queue_depth"]
        self._writer = BagWriter(bag_dir_for(p["name"] or default_bag_name(), p["output_root"]),
                                 chunk_size=p["chunk_size"])
        self.bag_dir = self._writer.bag_dir
        self._lock = threading.Lock()
        self._recording: dict[str, object] = {}
        self._refused: set[str] = set()
        self._last_progress = (time.monotonic(), 0)
        # Steady-clock timers: under use_sim_time a node-clock timer would stall while
        # the simulator is paused, and discovery must go on regardless.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._own_timers = [self.create_timer(p["discovery_period"], self.discover, clock=steady),
                        self.create_timer(p["progress_period"], self._log_progress, clock=steady),
                        self.create_timer(p["flush_period"], self._flush, clock=steady)]
        self.get_logger().info(f"recording to {self._writer.path}")
        self.discover()

    def _declare_all(self, **defaults) -> dict:
        """Declare each option as a parameter (so --ros-args -p works) and read it back."""
        return {key: self.declare_parameter(key, value).value for key, value in defaults.items()}

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded so far, per subscribed topic."""
        with self._lock:
            return self._writer.counts

    @property
    def recorded_topics(self) -> list[str]:
        """The topics subscribed so far."""
        return list(self._recording)

    def _selected(self, topic: str) -> bool:
        if self._wanted:
            return topic in self._wanted
        if _is_hidden(topic):
            return False
        return not (self._exclude and self._exclude.search(topic))

    def discover(self) -> None:
        """Subscribe to every selected topic that has appeared with a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recording or topic in self._refused or not self._selected(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}; recording {types[0]}")
            try:
                self._subscribe(topic, types[0], publishers)
            except BagError as exc:
                self._refused.add(topic)
                self.get_logger().error(f"not recording {topic}: {exc}")

    def _subscribe(self, topic: str, msg_type: str, publishers) -> None:
        offers = [from_rclpy(info.qos_profile) for info in publishers]
        request = request_for_offers(offers, self._depth)
        if len({(o.reliability, o.durability) for o in offers}) > 1:
            self.get_logger().warning(
                f"publishers of {topic} offer different QoS; subscribing "
                f"{request.reliability}/{request.durability} (some data may be missed)")
        cls = message_class(msg_type)
        with self._lock:
            self._writer.add_topic(topic, msg_type, offers)
        self._recording[topic] = self.create_subscription(
            cls, topic, self._callback_for(topic, cls), to_rclpy(request), raw=True)
        self.get_logger().info(
            f"recording {topic} [{msg_type}] {request.reliability}/{request.durability}")

    def _callback_for(self, topic: str, cls: type):
        write, now, lock = self._writer.write, self.get_clock().now, self._lock

        def record(data: bytes, info: dict) -> None:
            write(topic, data, now().nanoseconds, info["source_timestamp"],
                  (info.get("publication_sequence_number") or 0) & 0xFFFFFFFF)

        def callback(data: bytes, info: dict) -> None:
            with lock:
                if self._writer.closed:
                    return
                record(data, info)
                # Drain what else has arrived on this topic now: one executor wake-up
                # costs far more than a take, so under load the messages are taken in
                # bursts instead of one executor cycle each. Bounded, to stay fair to
                # the other topics.
                subscription = self._recording[topic]
                with subscription.handle:
                    for _ in range(_MAX_DRAIN):
                        taken = subscription.handle.take_message(cls, True)
                        if taken is None:
                            break
                        record(*taken)
        return callback

    def _log_progress(self) -> None:
        total = sum(self.counts.values())
        then, before = self._last_progress
        now = time.monotonic()
        self._last_progress = (now, total)
        self.get_logger().info(f"{total} messages on {len(self._recording)} topics "
                               f"({(total - before) / max(now - then, 1e-9):.0f}/s)")

    def _flush(self) -> None:
        with self._lock:
            if not self._writer.closed:
                self._writer.flush()

    def close(self) -> dict[str, int]:
        """Stop recording and finish the bag; returns the per-topic counts."""
        for timer in self._own_timers:
            timer.cancel()
        with self._lock:
            self._writer.close()
            return self._writer.counts
