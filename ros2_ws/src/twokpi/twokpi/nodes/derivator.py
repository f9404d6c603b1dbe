"""The derivator node: `/encoders` → `/joint_states` (angles and velocities, paper §6.1).

Runs on every measurement; the output carries the measurement's stamp, so downstream
nodes know exactly which instant a joint state describes.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from twokpi.core.derivator import Derivator
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import NS, joint_state, stamp_to_ns
from twokpi.nodes.health import Health
from twokpi.nodes.params import require
from twokpi.nodes.runner import parse_node_args, spin_node
from twokpi.nodes.qos import STREAM
from twokpi_interfaces.msg import EncoderState



class DerivatorNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("derivator", context=context, parameter_overrides=parameter_overrides)
        # Driven by the measurement stamps alone: no clock, hence no /clock subscription.
        self.set_parameters([Parameter("use_sim_time", value=False)])
        tau = require(self, "tau", float, "derivator time constant (s)")
        model = load_robot_model()
        self.names = list(model.joint_names)
        self.derivator = Derivator(model.encoder_resolution, tau=tau, clock=model.transition_clock)
        self.last_stamp_ns: int | None = None
        self.rejected = 0
        self.pub = self.create_publisher(JointState, "/joint_states", STREAM)
        sub = self.create_subscription(EncoderState, "/encoders", self._on_encoders, STREAM)
        self.health = Health(self, [sub], lambda: {"rejected": self.rejected})

    def _on_encoders(self, msg: EncoderState) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        why = self._invalid(msg, stamp_ns)
        if why:
            self.rejected += 1
            self.get_logger().error(f"rejected /encoders: {why}", throttle_duration_sec=2.0)
            return
        if list(msg.name) != self.names:
            order = [list(msg.name).index(n) for n in self.names]
        else:
            order = slice(None)
        counts = np.asarray(msg.count)[order]
        last = np.array([stamp_to_ns(t) for t in msg.last_transition], dtype=float)[order] / NS
        direction = np.asarray(msg.last_direction)[order]
        angle, velocity = self.derivator.update(stamp_ns / NS, counts, last, direction)
        self.last_stamp_ns = stamp_ns
        self.pub.publish(joint_state(self.names, stamp_ns, position=angle, velocity=velocity))

    def _invalid(self, msg: EncoderState, stamp_ns: int) -> str:
        n = len(self.names)
        if sorted(msg.name) != sorted(self.names):
            return f"joint names {list(msg.name)} are not {self.names}"
        if not (len(msg.count) == len(msg.last_transition) == len(msg.last_direction) == n):
            return "array lengths do not match the joint count"
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            return (f"stamp {stamp_ns / NS:.6f} s is not after the previous "
                    f"{self.last_stamp_ns / NS:.6f} s")
        if any(stamp_to_ns(t) > stamp_ns for t in msg.last_transition):
            return "a transition is stamped after the measurement"
        return ""


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-derivator", "derivator",
        "Joint angles and velocities from the encoders' counts and transition times "
        "(/encoders → /joint_states).", argv)
    return spin_node(lambda ctx: DerivatorNode(context=ctx), rclpy_args)
