"""The recorder node: raw subscriptions on the graph's topics into a rosbag2 MCAP bag.

Like `ros2 bag record`: it subscribes to the listed topics, or to every topic it
discovers (the graph is re-checked periodically), each with a QoS that matches all its
publishers (transient-local where they all offer it, so latched topics such as
/robot_description and /reference are received), takes the messages as serialized
bytes (no deserialization), and writes them with `BagWriter`: log time = arrival time
on the node's clock (sim time under use_sim_time, as rosbag2), publish time = the
publisher's source time. A topic is subscribed once it has a publisher, because only
then is its offered QoS known.

Why batches: an rclpy executor cycle costs about 300 µs of Python here, so one cycle
per message would take most of a core at the graph's ~1.3k messages/s. The
subscriptions therefore live on an inner node that no executor spins; a steady timer
takes whatever has arrived every `poll_period` (the DDS queues, `queue_depth` deep,
hold it meanwhile), and `twokpi.bag.stamping` dates each message from its arrival
stamp, so batching changes no log time.

The bag is written in place, as rosbag2 does: a file being recorded is incomplete by
nature, and what matters is the end. `close()` (called on Ctrl-C or SIGTERM by the
entry point) writes the summary and metadata; after a SIGKILL, `twokpi-bag-recover`
rebuilds them from the chunks already on disk (handed to the OS as they fill, and at
least every `flush_period` seconds).
"""

from __future__ import annotations

import re
import threading
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from twokpi.bag.errors import BagError
from twokpi.bag.mcap_writer import DEFAULT_CHUNK_SIZE, BagWriter, bag_dir_for
from twokpi.bag.qos import request_for_offers
from twokpi.bag.stamping import CLOCK_TOPIC, ArrivalClock, Sample
from twokpi.nodes.bag_ros import from_rclpy, message_class, to_rclpy
from twokpi.nodes.param_schema import RECORDER
from twokpi.nodes.params import declare
from twokpi.nodes.runner import ConfigError

#: Most messages taken from one subscription per poll (the rest waits for the next).
_MAX_TAKE = 2000


def default_bag_name() -> str:
    """A timestamped bag name, as rosbag2's default (rosbag2_YYYY_MM_DD-HH_MM_SS)."""
    return time.strftime("twokpi_%Y_%m_%d-%H_%M_%S")


def subscriptions_node(node_name: str) -> str:
    """The name of the inner node that holds a recorder's subscriptions (`Recorder`)."""
    return f"{node_name}_subscriptions"


def is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


class Taker:
    """A subscription that is read by `take` instead of by an executor."""

    def __init__(self, node: Node, topic: str, cls: type, qos: QoSProfile, record: bool):
        self.topic, self.cls, self.record = topic, cls, record
        self.subscription = node.create_subscription(cls, topic, lambda *_: None, qos, raw=True)

    def take(self, into: list[Sample]) -> None:
        handle = self.subscription.handle
        with handle:  # keeps the subscription alive while taking
            for _ in range(_MAX_TAKE):
                taken = handle.take_message(self.cls, True)
                if taken is None:
                    return
                data, info = taken
                # An RMW that does not stamp arrivals reports 0: take time is the best left.
                received = info["received_timestamp"] or time.time_ns()
                into.append(Sample(self.topic, data, received, info["source_timestamp"],
                                   (info.get("publication_sequence_number") or 0) & 0xFFFFFFFF,
                                   self.record))


class Recorder(Node):
    """Records topics to ``<output_root>/<name>/``; see the module docstring."""

    def __init__(self, *, name: str = "", output_root: str = "bags", topics: list[str] = (),
                 exclude: str = "", chunk_size: int = DEFAULT_CHUNK_SIZE, queue_depth: int = 100,
                 poll_period: float = 0.02, discovery_period: float = 0.5,
                 progress_period: float = 2.0, flush_period: float = 5.0,
                 node_name: str = "recorder", **node_kwargs):
        # Parameters are read once, at start: no parameter services to serve.
        node_kwargs.setdefault("start_parameter_services", False)
        super().__init__(node_name, **node_kwargs)
        # Each option is a parameter too, so that --ros-args -p works.
        try:
            p = declare(self, RECORDER, dict(
                name=name, output_root=output_root, topics=list(topics), exclude=exclude,
                chunk_size=chunk_size, queue_depth=queue_depth, poll_period=poll_period,
                discovery_period=discovery_period, progress_period=progress_period,
                flush_period=flush_period))
        except ConfigError as exc:
            raise BagError(str(exc)) from None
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
        self._inner = Node(subscriptions_node(node_name), context=self.context,
                           start_parameter_services=False, enable_rosout=False)
        self._takers: dict[str, Taker] = {}
        self._clock_takers: list[Taker] = []  # taken last: see `poll`
        self._refused: set[str] = set()
        sim_time = self.get_parameter("use_sim_time").value
        self._arrival = ArrivalClock(sim_time)
        if sim_time:
            # Sim time must be followed from the first /clock on, recorded or not.
            self._clock_takers.append(Taker(
                self._inner, CLOCK_TOPIC, ClockMsg,
                QoSProfile(depth=self._depth, reliability=ReliabilityPolicy.BEST_EFFORT),
                record=False))
        now = time.monotonic()
        self._last_progress = (now, 0)
        # [period, job, last run]; one steady timer runs them all after each poll.
        # Steady: under use_sim_time a node-clock timer would stall while the simulator
        # is paused.
        self._jobs = [[p["discovery_period"], self.discover, now],
                      [p["progress_period"], self._log_progress, now],
                      [p["flush_period"], self._flush, now]]
        self._timer = self.create_timer(p["poll_period"], self._tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording to {self._writer.path}")
        self.discover()

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded so far, per subscribed topic."""
        with self._lock:
            return self._writer.counts

    @property
    def recorded_topics(self) -> list[str]:
        """The topics subscribed so far."""
        return list(self._takers)

    def _selected(self, topic: str) -> bool:
        if self._wanted:
            return topic in self._wanted
        if is_hidden(topic):
            return False
        return not (self._exclude and self._exclude.search(topic))

    def discover(self) -> None:
        """Subscribe to every selected topic that has appeared with a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._takers or topic in self._refused or not self._selected(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if len(types) > 1:
                self.get_logger().warning(
                    f"{topic} has several types {types}; recording {types[0]}")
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
        taker = Taker(self._inner, topic, cls, to_rclpy(request), record=True)
        self._takers[topic] = taker
        if topic == CLOCK_TOPIC:
            self._clock_takers.append(taker)
        self.get_logger().info(
            f"recording {topic} [{msg_type}] {request.reliability}/{request.durability}")

    def poll(self) -> int:
        """Take and write everything that has arrived; returns the messages written.

        /clock is taken last, so every message of the batch arrived before the newest
        clock sample in it, and `ArrivalClock` dates it exactly.
        """
        samples: list[Sample] = []
        for taker in self._takers.values():
            if taker not in self._clock_takers:
                taker.take(samples)
        for taker in self._clock_takers:
            taker.take(samples)
        if not samples:
            return 0
        written = 0
        with self._lock:
            if self._writer.closed:
                return 0
            for log_time, s in self._arrival.stamp(samples, self.get_clock().now().nanoseconds):
                if s.record:
                    self._writer.write(s.topic, s.data, log_time, s.sent, s.sequence)
                    written += 1
        return written

    def _tick(self) -> None:
        self.poll()
        now = time.monotonic()
        for job in self._jobs:
            period, run, last = job
            if now - last >= period:
                job[2] = now
                run()

    def _log_progress(self) -> None:
        """The progress line (on stderr, as every log line): messages and MB so far."""
        with self._lock:
            total, size = sum(self._writer.counts.values()), self._writer.data_bytes
        then, before = self._last_progress
        now = time.monotonic()
        self._last_progress = (now, total)
        self.get_logger().info(f"{total} messages, {size / 1e6:.1f} MB on {len(self._takers)} "
                               f"topics ({(total - before) / max(now - then, 1e-9):.0f}/s)")

    def _flush(self) -> None:
        with self._lock:
            if not self._writer.closed:
                self._writer.flush()

    def close(self) -> dict[str, int]:
        """Take what has arrived, finish the bag; returns the per-topic counts."""
        self._timer.cancel()
        if not self._writer.closed and self.context.ok():
            self.poll()
        with self._lock:
            self._writer.close()
            counts = self._writer.counts
        self._inner.destroy_node()
        return counts
