"""A child process for the cross-process test: echoes /ping (EncoderState) to /pong.

Spun as every node script is (twokpi.nodes.runner.spin_node): SIGINT stops it between
callbacks. (Under rclpy.spin, a SIGINT landing as the executor built its wait set ended
it with an RCLError, exit 1, once in a fresh-clone run.)
"""

import sys

from rclpy.node import Node
from twokpi.nodes.runner import spin_node
from twokpi_interfaces.msg import EncoderState


def make_echo(context) -> Node:
    node = Node("echo", context=context)
    pong = node.create_publisher(EncoderState, "/pong", 10)

    def echo(msg: EncoderState) -> None:
        msg.count = [c + 1 for c in msg.count]
        pong.publish(msg)

    node.create_subscription(EncoderState, "/ping", echo, 10)
    print("echo ready", flush=True)
    return node


if __name__ == "__main__":
    sys.exit(spin_node(make_echo, sys.argv))
