"""Each node's health on `/diagnostics` (diagnostic_msgs/DiagnosticArray).

A node reports one DiagnosticStatus named after itself: OK, WARN or ERROR with a
message, plus key-values (counters, whether its inputs are connected). It is sent
when the level or message changes and once a second (wall clock) otherwise, so
rqt_runtime_monitor, Foxglove or the graph script can follow it. `inputs_connected`
turns true once every input subscription is matched with a publisher: the graph
script waits for that on every node before it starts the physics.
"""

from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from twokpi.nodes.qos import STREAM

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}


class Health:
    """The diagnostics of one node; `set(level, message)` on every change of state."""

    def __init__(self, node: Node, inputs=(), values: Callable[[], dict] | None = None):
        self.node = node
        self.inputs = list(inputs)
        self.values = values or dict
        self.level, self.message = OK, "running"
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", STREAM)
        self._connected = not self.inputs
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(1.0, self.publish, clock=wall)
        node.create_timer(0.05, self._check_inputs, clock=wall)

    @property
    def inputs_connected(self) -> bool:
        return self._connected

    def _check_inputs(self) -> None:
        connected = all(sub.get_publisher_count() > 0 for sub in self.inputs)
        if connected != self._connected:
            self._connected = connected
            self.publish()

    def set(self, level: int, message: str) -> None:
        """Report a new state; logged and published at once if it differs from the last."""
        if (level, message) == (self.level, self.message):
            return
        self.level, self.message = level, message
        log = {OK: self.node.get_logger().info, WARN: self.node.get_logger().warning,
               ERROR: self.node.get_logger().error}[level]
        log(f"health {LEVEL_NAMES[level]}: {message}")
        self.publish()

    def publish(self) -> None:
        status = DiagnosticStatus(level=self.level, name=self.node.get_name(),
                                  message=self.message, hardware_id="twokpi")
        values = {"inputs_connected": self._connected, **self.values()}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
