"""The sender check of one periodic input, by the ROS graph (the decision: core/senders.py).

Per sample it reads the subscription's matched-publisher count (DDS's own, about 1.5 µs
here): a second writer is matched before any of its samples can arrive, so no sample of
an intruder is ever taken. The graph's census of the topic's publishers (names, GIDs;
about 45 µs) runs when that count changes, when the subscription's matched event comes,
every CENSUS_EVERY samples otherwise, and on every sample while the graph has not named
a matched publisher yet (the first instants of a run).
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from twokpi.core.senders import Publisher, Verdict, judge
from twokpi.nodes.validation import SENDERS

#: Samples between two censuses while nothing has changed: at most one each 100 ms at the
#: 4 ms measurement period (a writer that replaced the sender between two samples, the
#: one change the matched count cannot show, is found within that).
CENSUS_EVERY = 25


class SenderCheck:
    """Takes a topic's samples only while its one publisher is its sender (SENDERS)."""

    def __init__(self, node: Node, topic: str):
        self.node, self.topic = node, topic
        self.sender = "/" + SENDERS[topic]
        self.sub = None
        self.verdict = judge(self.sender, 0, ())
        self.on_change: Callable[[SenderCheck], None] = lambda check: None
        self._matched = -1  # the matched count the verdict was made with
        self._samples = 0
        #: Samples refused while the graph had not named every publisher (not rejections:
        #: nothing was wrong with them; on /diagnostics as "unconfirmed <topic>").
        self.unconfirmed = 0

    def event_callbacks(self) -> SubscriptionEventCallbacks:
        """For the subscription this checks (create_subscription's event_callbacks)."""
        return SubscriptionEventCallbacks(matched=lambda info: self._census())

    def attach(self, sub) -> None:
        self.sub = sub

    def check(self) -> Verdict:
        """The verdict for the sample being taken now."""
        self._samples += 1
        if (self.sub.get_publisher_count() != self._matched or self.verdict.code == "unconfirmed"
                or self._samples >= CENSUS_EVERY):
            self._census()
        if self.verdict.code == "unconfirmed":
            self.unconfirmed += 1
        return self.verdict

    def poll(self) -> Verdict:
        """The verdict from a census now (with no sample: while the graph connects)."""
        self._census()
        return self.verdict

    def _census(self) -> None:
        self._samples = 0
        self._matched = self.sub.get_publisher_count()
        publishers = [Publisher(i.node_name, i.node_namespace, bytes(i.endpoint_gid).hex())
                      for i in self.node.get_publishers_info_by_topic(self.topic)]
        verdict, before = judge(self.sender, self._matched, publishers), self.verdict
        if verdict.code == "foreign" and verdict.intruders != before.intruders:
            self.node.get_logger().error(
                f"foreign publisher on {self.topic}: {verdict.why}; the topic's samples are "
                "refused while it is there")
        elif before.code == "foreign" and verdict.code != "foreign":
            self.node.get_logger().info(f"{self.topic}: the foreign publisher has left")
        self.verdict = verdict
        if (verdict.code == "foreign") != (before.code == "foreign") or \
                verdict.intruders != before.intruders:
            self.on_change(self)
