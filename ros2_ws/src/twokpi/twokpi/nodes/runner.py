"""The `main()` every node script shares: --help, default parameters file, clean exit.

A node script is `twokpi-<name> [--params-file FILE] [--ros-args ...]`. The graph's
parameters YAML (twokpi_bringup/config/twokpi.yaml) is loaded first, so that
`--ros-args -p name:=value` given by the user overrides it, as with `ros2 run`.
SIGINT and SIGTERM shut the node down cleanly (its `close()` runs).
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

ROS_ARGS_HELP = (
    "ROS arguments follow --ros-args, as with `ros2 run`: for example\n"
    "  --ros-args -p mode:=realtime -r __node:=sim2 --log-level debug\n"
    "Parameters not given on the command line come from --params-file."
)


def default_params_file() -> str:
    from twokpi_bringup import params_file

    return str(params_file())


def parse_node_args(
    prog: str, description: str, argv: Sequence[str] | None = None,
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
) -> tuple[argparse.Namespace, list[str]]:
    """Parse the script's own options; return them and the argv to give rclpy.init."""
    argv = list(sys.argv if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog=prog, description=description, epilog=ROS_ARGS_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--params-file", default=None,
        help="ROS parameters YAML (default: the graph's twokpi_bringup/config/twokpi.yaml)",
    )
    if add_arguments:
        add_arguments(parser)
    own = remove_ros_args(argv)[1:]
    args = parser.parse_args(own)
    params = args.params_file or default_params_file()
    ros_args = _user_ros_args(argv)
    return args, [argv[0], "--ros-args", "--params-file", params, *ros_args]


def _user_ros_args(argv: list[str]) -> list[str]:
    """The arguments after each --ros-args (up to its closing --), flattened."""
    out: list[str] = []
    inside = False
    for arg in argv[1:]:
        if arg == "--ros-args":
            inside = True
        elif inside and arg == "--":
            inside = False
        elif inside:
            out.append(arg)
    return out


def spin_node(make_node: Callable[[rclpy.context.Context], Node], rclpy_args: list[str]) -> int:
    """Create the node in a fresh context and spin it until SIGINT/SIGTERM; 0 on clean exit."""
    context = rclpy.context.Context()
    rclpy.init(args=rclpy_args, context=context, signal_handler_options=SignalHandlerOptions.ALL)
    node = None
    try:
        node = make_node(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as err:
        print(f"{rclpy_args[0]}: {err}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close:
                close()
            node.destroy_node()
        context.try_shutdown()
    return 0


class ConfigError(ValueError):
    """A parameter value the node cannot work with: reported in one line, exit code 2."""
