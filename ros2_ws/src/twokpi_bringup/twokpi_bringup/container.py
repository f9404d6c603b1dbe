"""twokpi-container: several nodes of the graph in one process, like a ROS 2 component
container.

    twokpi-container sim derivator [--params-file FILE] [--ros-args -p sim:mode:=realtime]

The nodes stay separate rclpy nodes with their own names, parameters, topics and
services; they share one process, one context (one DDS participant) and one
EventsExecutor thread, so a message from one to the other is handed over inside the
process (no socket, no second process to wake). Each node takes its section of the
parameters file as when it runs alone; a `-p` override must name its node
(`-p sim:mode:=realtime`). `twokpi-graph --group` starts these containers.
"""

from __future__ import annotations

import argparse
import sys

from twokpi.nodes.runner import parse_node_args, spin_nodes
from twokpi.rosenv import apply_ros_defaults


def node_classes() -> dict:
    from twokpi.nodes.inprocess import NODE_CLASSES

    return NODE_CLASSES


def main(argv=None) -> int:
    apply_ros_defaults()
    argv = list(sys.argv if argv is None else argv)
    names: list[str] = []

    def add_arguments(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("nodes", nargs="+", metavar="NODE",
                            help=f"nodes to run here: {', '.join(node_classes())}")

    args, rclpy_args = parse_node_args(
        "twokpi-container", "",
        "Several nodes of the 2kπ graph in one process (one context, one executor), still "
        "separate nodes talking over their topics.", argv, add_arguments)
    classes = node_classes()
    for name in args.nodes:
        if name not in classes:
            print(f"twokpi-container: unknown node {name!r} (known: {', '.join(classes)})",
                  file=sys.stderr)
            return 2
        if name in names:
            print(f"twokpi-container: node {name!r} given twice", file=sys.stderr)
            return 2
        names.append(name)
    return spin_nodes([lambda ctx, cls=classes[n]: cls(context=ctx) for n in names],
                      rclpy_args)



if __name__ == "__main__":
    raise SystemExit(main())
