"""A rogue node, as its own process: a foreign publisher of the chain's periodic streams.

It publishes on /encoders, /joint_states, /joint_velocity_setpoint and /joint_efforts
under its own name, and floods the two command topics: well-formed messages, stamped
with the latest sim time heard on /clock, FLOOD of each per /clock tick (the
simulator's clock_period, 12 ms: the control instants), with a speed and torques far
from any the controllers send. Stopped (SIGINT or SIGTERM), it waits until its messages
are delivered and prints, per topic, when (time.monotonic()) its publisher was first
matched, then how many it sent on each command topic.

    python rogue.py [FLOOD]
"""

from __future__ import annotations

import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from twokpi.nodes.convert import joint_state, stamp_to_ns
from twokpi.nodes.qos import STREAM
from twokpi.nodes.runner import flush_publishers
from twokpi_interfaces.msg import EncoderState

ARM = ["theta1", "theta2", "theta3"]
TOPICS = {"/encoders": EncoderState, "/joint_states": JointState,
          "/joint_velocity_setpoint": JointState, "/joint_efforts": JointState}


class Rogue(Node):
    def __init__(self, context, flood: int):
        super().__init__("rogue", context=context)
        self.flood = flood
        self.matched: dict[str, float] = {}
        self.pubs = {topic: self.create_publisher(
            kind, topic, STREAM, event_callbacks=PublisherEventCallbacks(
                matched=lambda info, topic=topic: self.matched.setdefault(topic, time.monotonic())))
            for topic, kind in TOPICS.items()}
        self.sent = 0
        self.create_subscription(Clock, "/clock", self._on_clock, STREAM)

    def _on_clock(self, msg: Clock) -> None:
        setpoints, efforts = self.pubs["/joint_velocity_setpoint"], self.pubs["/joint_efforts"]
        if not (setpoints.get_subscription_count() and efforts.get_subscription_count()):
            return  # not matched yet: what it sent would be lost, not rejected
        t = stamp_to_ns(msg.clock)
        for _ in range(self.flood):
            setpoints.publish(joint_state(ARM, t, velocity=np.full(3, 2.0)))
            efforts.publish(joint_state(ARM, t, effort=np.array([10.0, -20.0, 10.0])))
            self.sent += 1


def main() -> int:
    stop = {"now": False}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.update(now=True))
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Rogue(context, int(sys.argv[1]) if len(sys.argv) > 1 else 4)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    print("rogue up", flush=True)
    while not stop["now"]:
        executor.spin_once(timeout_sec=0.1)
    flush_publishers(node, timeout=5.0)  # what it counts as sent has been delivered
    for topic, wall in node.matched.items():
        print(f"matched {topic} {wall:.6f}")
    print(f"sent {node.sent}", flush=True)
    node.destroy_node()
    context.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
