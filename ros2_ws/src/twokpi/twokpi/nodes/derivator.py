"""The derivator node: `/encoders` → `/joint_states` (angles and velocities, paper §6.1).

Runs on every measurement; the output carries the measurement's stamp, so downstream
nodes know exactly which instant a joint state describes. /encoders is checked
(nodes/validation.check_encoders, against the sim time of /clock) and taken from the
simulator only; a measurement not after the previous one is rejected ("order"). Both
streams travel as CDR bytes read and written in place (nodes/streams.py).
"""

from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState
from twokpi_interfaces.msg import EncoderState

from twokpi.core.derivator import Derivator
from twokpi.core.model import load_robot_model
from twokpi.nodes.convert import NS
from twokpi.nodes.health import Health
from twokpi.nodes.param_schema import DERIVATOR
from twokpi.nodes.params import declare
from twokpi.nodes.qos import CHAIN_INPUT, STREAM
from twokpi.nodes.runner import parse_node_args, spin_node
from twokpi.nodes.streams import encoder_arrays, encoder_wire, joint_wire, raw_input
from twokpi.nodes.validation import InputGuard, check_encoders


class DerivatorNode(Node):
    def __init__(self, context=None, parameter_overrides=None):
        super().__init__("derivator", context=context, parameter_overrides=parameter_overrides)
        tau = declare(self, DERIVATOR)["tau"]
        model = load_robot_model()
        self.names = list(model.joint_names)
        self.derivator = Derivator(model.encoder_resolution, tau=tau, clock=model.transition_clock)
        self.last_stamp_ns: int | None = None
        self.guard = InputGuard(
            self, "/encoders",
            lambda m, now: check_encoders(m, self.names, model.encoder_resolution, now))
        self.input = raw_input(self, EncoderState, "/encoders", self.guard,
                               encoder_arrays(encoder_wire(model)), self._on_encoders,
                               CHAIN_INPUT)
        self.pub = self.create_publisher(JointState, "/joint_states", STREAM)
        self.out = joint_wire("/joint_states", model)
        self.health = Health(self, [self.input.sub], lambda: {
            "rejected": self.guard.rejected_total}, (self.guard,), (self.input.senders,))

    def _on_encoders(self, data: bytes) -> None:
        taken = self.input.take(data, self.get_clock().now().nanoseconds)
        if taken is None:
            return
        stamp_ns, arrays = taken
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            self.guard.reject("order", f"stamp {stamp_ns / NS:.6f} s is not after the "
                                       f"previous {self.last_stamp_ns / NS:.6f} s")
            return
        angle, velocity = self.derivator.update(stamp_ns / NS, arrays.counts,
                                                arrays.last_transition, arrays.last_direction)
        self.last_stamp_ns = stamp_ns
        self.pub.publish(self.out.write(stamp_ns, position=angle, velocity=velocity))


def main(argv=None) -> int:
    _, rclpy_args = parse_node_args(
        "twokpi-derivator", "derivator",
        "Joint angles and velocities from the encoders' counts and transition times "
        "(/encoders → /joint_states).", argv)
    return spin_node(lambda ctx: DerivatorNode(context=ctx), rclpy_args)
