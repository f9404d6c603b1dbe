"""Each node's health on `/diagnostics` (diagnostic_msgs/DiagnosticArray).

A node reports one DiagnosticStatus named after itself: OK, WARN or ERROR with a
message, plus key-values (counters, whether its inputs are connected). It is sent
when the level or message changes and once a second (wall clock) otherwise, so
rqt_runtime_monitor, Foxglove or the graph script can follow it, and at the node's
first check (a node with no inputs has no change to tell). It is transient-local
(qos.DIAGNOSTICS): a reader that asks for it hears the state when it joins.
`inputs_connected` turns true once every input subscription (and /clock, on sim time) is
matched with a publisher and the ROS graph names each periodic input's publisher as its
sender (nodes/senders.py): the graph script waits for that on every node before it starts
the physics, and for the subscriptions each of its periodic outputs (validation.SENDERS,
and /clock) has matched on the publisher's side ("subscribers <topic>"): a message sent
before that is lost, and a lockstep run that lost its first messages would not be
deterministic. The check runs every CHECK_CONNECTING until then and while those
subscriptions still change, every CHECK_CONNECTED afterwards (a wake-up fewer per 50 ms in
every node of a running graph).

The node sets its own state (`set`: ERROR for a fault, WARN for a degraded mode);
on top of it, bad input messages rejected by the node's InputGuards within the last
REJECTION_WINDOW raise the level to at least WARN and are counted per topic and
reason in the key-values ("rejected <topic> <code>"), beside the messages taken
("accepted <topic>"). A foreign publisher on a periodic input raises it to ERROR, at
once, naming the intruder ("foreign <topic>": node and GID) while it is there; the
samples of a periodic input refused while the graph had not named its publisher yet are
counted too ("unconfirmed <topic>", nodes/senders.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from twokpi.nodes.qos import DIAGNOSTICS
from twokpi.nodes.senders import SenderCheck
from twokpi.nodes.validation import SENDERS, InputGuard, rejection_counts

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: The outputs whose matched subscriptions a node reports ("subscribers <topic>").
PERIODIC_OUTPUTS = (*SENDERS, "/clock")
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
#: Wall seconds over which rejected input messages keep the node at WARN.
REJECTION_WINDOW = 0.5
#: Wall seconds between two checks of the input subscriptions' matches: while they are
#: not all matched, and once they are.
CHECK_CONNECTING, CHECK_CONNECTED = 0.05, 0.5
#: Wall seconds after the last change of an output's matched subscriptions during which
#: the checks stay at CHECK_CONNECTING.
OUTPUTS_SETTLE = 2.0


class Health:
    """The diagnostics of one node; `set(level, message)` on every change of state."""

    def __init__(self, node: Node, inputs=(), values: Callable[[], dict] | None = None,
                 guards: tuple[InputGuard, ...] = (), senders: tuple[SenderCheck, ...] = ()):
        self.node = node
        self.inputs = list(inputs)
        # The node's /clock readers (its TimeSource's on sim time, the planner's own) are
        # inputs too: until they have matched the clock, every measurement is in its future.
        self.inputs += [sub for sub in node.subscriptions
                        if sub.topic_name == "/clock" and sub not in self.inputs]
        self.senders = tuple(senders)
        for check in self.senders:
            check.on_change = lambda _check: self._refresh()
        self.values = values or dict
        self.guards = tuple(guards)
        self.own = (OK, "running")
        self.level, self.message = self.own
        self._recent_rejections = 0
        self._counted = 0
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS)
        self._connected = not self.inputs
        self.outputs = [p for p in node.publishers if p.topic_name in PERIODIC_OUTPUTS]
        self._matched = self._output_matches()
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall = wall
        node.create_timer(1.0, self.publish, clock=wall)
        self._told = False  # a node with no inputs has no change to tell: its first check tells
        self._matched_at = time.monotonic()
        self._input_period = CHECK_CONNECTING
        self._input_timer = node.create_timer(CHECK_CONNECTING, self._check_inputs, clock=wall)
        if self.guards:
            node.create_timer(REJECTION_WINDOW, self._check_rejections, clock=wall)

    @property
    def inputs_connected(self) -> bool:
        return self._connected

    def _output_matches(self) -> dict[str, int]:
        return {p.topic_name: p.get_subscription_count() for p in self.outputs}

    def _check_inputs(self) -> None:
        matched = self._output_matches()
        if matched != self._matched:
            self._matched = matched
            self._matched_at = time.monotonic()
            self.publish()
        verdicts = [check.poll().code for check in self.senders]  # each, to report each
        connected = (all(sub.get_publisher_count() > 0 for sub in self.inputs)
                     and not any(verdicts))
        if connected != self._connected or not self._told:
            self._connected = connected
            self.publish()
        # Fast while connecting and while subscribers of its outputs still come (a graph
        # starting: the graph script waits for each), slow in a settled graph.
        settling = not connected or time.monotonic() - self._matched_at < OUTPUTS_SETTLE
        period = CHECK_CONNECTING if settling else CHECK_CONNECTED
        if period != self._input_period:
            self._input_period = period
            self.node.destroy_timer(self._input_timer)
            self._input_timer = self.node.create_timer(period, self._check_inputs,
                                                       clock=self._wall)

    def _check_rejections(self) -> None:
        total = sum(g.rejected_total for g in self.guards)
        self._recent_rejections, self._counted = total - self._counted, total
        self._refresh()

    def set(self, level: int, message: str) -> None:
        """Report the node's own state; logged once when it changes."""
        if (level, message) == self.own:
            return
        self.own = (level, message)
        # rclpy ties a severity to each line that logs: one line per level.
        logger, text = self.node.get_logger(), f"health {LEVEL_NAMES[level]}: {message}"
        if level == ERROR:
            logger.error(text)
        elif level == WARN:
            logger.warning(text)
        else:
            logger.info(text)
        self._refresh()

    def _refresh(self) -> None:
        level, message = self.own
        for check in self.foreign():
            level = ERROR
            message += f"; foreign publisher on {check.topic}: {check.verdict.why}"
        if self._recent_rejections:
            level = max(level, WARN)
            message += (f"; {self._recent_rejections} bad input messages rejected in "
                        f"{REJECTION_WINDOW:g} s")
        if (level, message) != (self.level, self.message):
            self.level, self.message = level, message
            self.publish()

    def foreign(self) -> list[SenderCheck]:
        """The periodic inputs that have a foreign publisher now."""
        return [check for check in self.senders if check.verdict.code == "foreign"]

    def publish(self) -> None:
        self._told = True
        status = DiagnosticStatus(level=self.level, name=self.node.get_name(),
                                  message=self.message, hardware_id="twokpi")
        values = {"inputs_connected": self._connected,
                  **{f"subscribers {t}": n for t, n in self._matched.items()}, **self.values(),
                  **{f"accepted {g.topic}": g.accepted for g in self.guards},
                  **{f"unconfirmed {c.topic}": c.unconfirmed for c in self.senders},
                  **{f"rejected {k}": n for k, n in rejection_counts(*self.guards).items()},
                  **{f"foreign {c.topic}": ", ".join(map(str, c.verdict.intruders))
                     for c in self.foreign()}}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
