"""The bad-input rig: a node alone against a feeder that plays the rest of the graph.

The feeder publishes /clock and the node's inputs and records its outputs and its
/diagnostics. A periodic input (validation.SENDERS) is taken from its sender only, as
the ROS graph names it: the feeder publishes each one through a node of its sender's
name; "rogue" is the node of a foreign publisher. `BadInputRig.run` drives a table of
bad messages, one per instant: at each instant the bad message comes first (and must be
rejected, counted), then the good input, and the node's one output of that instant is
collected, so a test compares what a bad message would have changed.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from twokpi.nodes.convert import ns_to_stamp, stamp_to_ns
from twokpi.nodes.qos import STREAM
from twokpi.nodes.validation import SENDERS

#: (reason code, message) rows of a table of bad messages.
Case = tuple[str, Any]
#: (topic, message, condition to spin for once it is published, or None) of a good input.
Send = tuple[str, Any, "Callable[[], bool] | None"]


class Feeder(Node):
    """Publishes /clock and a node's inputs; records its outputs and its diagnostics."""

    def __init__(self, context, name="feeder"):
        super().__init__(name, context=context)
        self.pubs = {}
        self.got: dict[str, list] = {}
        self.statuses: dict[str, dict[str, str]] = {}
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, STREAM)
        self.open("/clock", Clock)

    def open(self, topic, kind, qos=STREAM, node: Node | None = None):
        """A publisher of `topic`, on `node` (the node whose name it needs) or this one."""
        self.pubs[topic] = (node or self).create_publisher(kind, topic, qos)
        return self.pubs[topic]

    def record(self, topic, kind):
        self.got[topic] = []
        self.create_subscription(kind, topic, self.got[topic].append, STREAM)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.statuses[s.name] = {kv.key: kv.value for kv in s.values}

    def at(self, topic, stamp_ns):
        return [m for m in self.got[topic] if stamp_to_ns(m.header.stamp) == stamp_ns]

    def connected(self) -> bool:
        return (all(p.get_subscription_count() > 0 for t, p in self.pubs.items() if t != "/clock")
                and all(s.get_publisher_count() > 0 for s in self.subscriptions))


def counts_of(cases: Iterable[Case]) -> dict[str, int]:
    """{code: how many rows of `cases` have it}."""
    return dict(Counter(case[0] for case in cases))


@dataclass
class BadInputRig:
    executor: Any
    feeder: Feeder
    rogue: Node
    senders: dict[str, Node] = field(default_factory=dict)

    def open(self, topic: str, kind) -> None:
        """The feeder's publisher of `topic`, on a node of the topic's sender's name."""
        name = SENDERS.get(topic)
        if name is not None and name not in self.senders:
            self.senders[name] = self.executor.add(Node(name, context=self.executor.context))
        self.feeder.open(topic, kind, node=self.senders.get(name))

    def ready(self) -> None:
        """Until every publisher and subscription of the feeder is matched."""
        assert self.executor.spin_until(self.feeder.connected, timeout=20)

    def clock(self, node, t_ns: int) -> None:
        """Publish /clock = t_ns and spin until `node` has that sim time."""
        self.feeder.pubs["/clock"].publish(Clock(clock=ns_to_stamp(t_ns)))
        assert self.executor.spin_until(lambda: node.get_clock().now().nanoseconds == t_ns)

    def send(self, topic: str, msg, until: Callable[[], bool] | None = None) -> None:
        self.feeder.pubs[topic].publish(msg)
        if until is not None:
            assert self.executor.spin_until(until)

    def send_bad(self, guard, topic: str, code: str, msg) -> None:
        """Publish a bad message, spin until it is rejected."""
        before = guard.rejected_total
        self.feeder.pubs[topic].publish(msg)
        assert self.executor.spin_until(lambda: guard.rejected_total > before), code
        assert guard.rejected_total == before + 1

    def output_at(self, topic: str, t_ns: int):
        """The node's one message on `topic` stamped t_ns (spins until it is there)."""
        assert self.executor.spin_until(lambda: self.feeder.at(topic, t_ns))
        (msg,) = self.feeder.at(topic, t_ns)
        return msg

    def run(self, node, guard, topic: str, table: Callable[[int], list[Case]],
            instants: list[int], output: str, before: Callable[[int], list[Send]] | None = None,
            good: Callable[[int], list[Send]] = lambda t: []) -> list:
        """Per instant: clock, `before(t)`, the next bad row of `table(t)` (none at the
        first instant: the baseline), `good(t)`; the node's outputs on `output`, in order.

        `table(t)` builds the rows stamped for instant t; instants[k] gets row k - 1.
        """
        assert len(instants) == len(table(0)) + 1
        outputs = []
        for k, t in enumerate(instants):
            self.clock(node, t)
            for send in (before(t) if before else []):
                self.send(*send)
            if k:
                self.send_bad(guard, topic, *table(t)[k - 1])
            for send in good(t):
                self.send(*send)
            outputs.append(self.output_at(output, t))
        return outputs

    def wait_rejected(self, node_name: str, expected: dict[str, int]) -> None:
        """Until the node's /diagnostics count those rejections ('rejected <topic> <code>')."""
        def counted():
            values = self.feeder.statuses.get(node_name, {})
            return all(values.get(f"rejected {k}") == str(n) for k, n in expected.items())
        assert self.executor.spin_until(counted, timeout=5.0), \
            self.feeder.statuses.get(node_name)


@pytest.fixture
def rig(executor) -> BadInputRig:
    return BadInputRig(executor, executor.add(Feeder(executor.context)),
                       executor.add(Node("rogue", context=executor.context)))
