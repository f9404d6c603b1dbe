"""The `main()` every node script shares: --help, default parameters file, clean exit.

A node script is `twokpi-<name> [--params-file FILE] [--ros-args ...]`. The graph's
parameters YAML (twokpi_bringup/config/twokpi.yaml) is loaded first, so that
`--ros-args -p name:=value` given by the user overrides it, as with `ros2 run`.
SIGINT and SIGTERM shut the node down cleanly, between callbacks, once it has handled
the messages it had received (`drain_inputs`); its `close()` runs.
A node whose name is already on the graph (a second simulator started by hand on a
running graph) says so and exits 2 before it publishes anything (nodes/presence.py:
its name's lock, and discovery where the locks cannot answer); a node a graph script
starts (IN_GRAPH set) skips that check: the script has checked the domain already.
"""

from __future__ import annotations

import argparse
import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from twokpi.nodes.presence import NameTaken, claim_node_name

ROS_ARGS_HELP = (
    "ROS arguments follow --ros-args, as with `ros2 run`: for example\n"
    "  --ros-args -p mode:=realtime -r __node:=sim2 --log-level debug\n"
    "Parameters not given on the command line come from --params-file."
)


#: Where the graph's parameters live: twokpi_bringup's config/, found as data (the
#: bringup package depends on this one, so this one must not import it).
PARAMS_PACKAGE, PARAMS_FILE = "twokpi_bringup", "config/twokpi.yaml"


def default_params_file() -> str:
    """The graph's parameters YAML: beside this package in the source tree (an editable
    install, as `make setup` makes), else in twokpi_bringup's share folder (installed)."""
    source = Path(__file__).resolve().parents[3] / PARAMS_PACKAGE / PARAMS_FILE
    if source.is_file():
        return str(source)
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory(PARAMS_PACKAGE)) / PARAMS_FILE)


def parse_node_args(
    prog: str, node_name: str, description: str, argv: Sequence[str] | None = None,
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
    global _script_node
    _script_node = node_name
    try:
        params = args.params_file or default_params_file()
    except (LookupError, OSError):  # no ament index, or twokpi_bringup not in it
        parser.error("no default parameters file (twokpi_bringup is not installed): "
                     "give --params-file FILE")
    ros_args = _user_ros_args(argv, node_name)
    return args, [argv[0], "--ros-args", "--params-file", params, *ros_args]


def _user_ros_args(argv: list[str], node_name: str = "") -> list[str]:
    """The arguments after each --ros-args (up to its closing --), flattened.

    rcl ranks a node's section of a parameters file above a bare `-p name:=value`
    (a rule for every node), so a bare override would lose against the YAML. It is
    therefore qualified with the node's name (after any `-r __node:=` remap).
    """
    out: list[str] = []
    inside = False
    for arg in argv[1:]:
        if arg == "--ros-args":
            inside = True
        elif inside and arg == "--":
            inside = False
        elif inside:
            out.append(arg)
    node_name = node_name_of(out, node_name)
    if node_name:
        for i, arg in enumerate(out[:-1]):
            if arg in ("-p", "--param") and ":" not in out[i + 1].split(":=", 1)[0]:
                out[i + 1] = f"{node_name}:{out[i + 1]}"
    return out


#: The node name the script's parse_node_args was given (before any `__node:=` remap).
_script_node = ""
#: Set in the environment of the nodes a graph script starts (twokpi_bringup.graph).
IN_GRAPH = "TWOKPI_IN_GRAPH"


def node_name_of(rclpy_args: list[str], default: str) -> str:
    """The name the node will have: the last `-r __node:=NAME` remap, else `default`."""
    name = default
    for i, arg in enumerate(rclpy_args[:-1]):
        if arg in ("-r", "--remap") and rclpy_args[i + 1].startswith("__node:="):
            name = rclpy_args[i + 1].split(":=", 1)[1]
    return name


def spin_node(make_node: Callable[[rclpy.context.Context], Node], rclpy_args: list[str]) -> int:
    """Create the node in a fresh context and spin it until SIGINT/SIGTERM; 0 on clean exit."""
    return spin_nodes([make_node], rclpy_args)


def spin_nodes(makers: Sequence[Callable[[rclpy.context.Context], Node]],
               rclpy_args: list[str]) -> int:
    """Create the nodes in one fresh context, spin them on one executor until
    SIGINT/SIGTERM; 0 on clean exit.

    Several nodes make a container process (twokpi_bringup/container.py): still separate
    nodes talking over their topics. The signals only set a flag that is checked
    between callbacks, so a callback is never cut in half (the simulator publishes
    /clock and /encoders of one instant together, the recorder finishes the message it
    is writing). Once the nodes are built, what start-up allocated is frozen out of the
    garbage collector (realtime.freeze_startup), so no collection walks it between two
    messages, and with TWOKPI_FIFO_PRIORITY the process goes real-time (realtime.set_fifo).
    """
    from twokpi.nodes.realtime import FIFO_ENV, fifo_priority, freeze_startup, set_fifo

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    context = rclpy.context.Context()
    rclpy.init(args=rclpy_args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    executor = None
    name_lock = None
    stopped = False
    try:
        try:
            priority = fifo_priority(os.environ.get(FIFO_ENV))
        except ValueError as err:
            raise ConfigError(f"{FIFO_ENV}: {err}") from None
        name = node_name_of(rclpy_args, _script_node) if len(makers) == 1 else ""
        if name and not os.environ.get(IN_GRAPH):
            try:
                name_lock = claim_node_name(context, name)
            except NameTaken as found:
                domain = os.environ.get("ROS_DOMAIN_ID", "0")
                raise ConfigError(f"a node named '{name}' is already on the graph "
                                  f"(ROS_DOMAIN_ID={domain}; seen by {found}): not starting "
                                  "a second one. Use another domain (export ROS_DOMAIN_ID=N) "
                                  f"or another name (--ros-args -r __node:={name}2)") from None
        for make in makers:
            nodes.append(make(context))
        executor = make_executor(context)
        for node in nodes:
            executor.add_node(node)
        freeze_startup()
        if priority:
            try:
                set_fifo(priority)
            except PermissionError as err:
                raise ConfigError(f"{FIFO_ENV}={priority}: {err}") from None
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        stopped = True
    except ConfigError as err:
        print(f"{rclpy_args[0]}: {err}", file=sys.stderr)
        return 2
    finally:
        # A stop that hangs says where: every thread's stack on stderr (the node's log).
        faulthandler.dump_traceback_later(STOP_DUMP_AFTER)
        if executor is not None:
            # The executor lets go of the nodes' entities before they are destroyed, as
            # rclpy.spin does. (Before, they were destroyed under a live events executor;
            # twice in some thousand stops a derivator did not exit within 20 s, cause
            # not found.)
            for node in nodes:
                executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)
            if stopped:
                drain_inputs(nodes, context)
        for node in nodes:
            close = getattr(node, "close", None)
            if close:
                close()
            flush_publishers(node)
        limit_teardown()
        for node in nodes:
            node.destroy_node()
        context.try_shutdown()
        if name_lock is not None:
            name_lock.handle.close()
    return 0


def limit_teardown(limit: float | None = None) -> None:
    """End the process by SIGALRM (exit status TEARDOWN_CUT) if it is still running
    `limit` wall seconds (default TEARDOWN_LIMIT) from now.

    Called once the node's own work is done (closed, last messages acknowledged), before
    rcl tears it down: about once in a few thousand stops rclpy's `destroy_node` never
    returns (docs/faults.md), spinning inside rcl_node_fini with the GIL held, so only
    the kernel's default action on the alarm can end it; no Python thread could.
    """
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.setitimer(signal.ITIMER_REAL, TEARDOWN_LIMIT if limit is None else limit)


def ended_cleanly(code: int | None) -> bool:
    """A node script's exit status that says it stopped cleanly: 0, or its teardown
    cut by `limit_teardown` after its work was done."""
    return code in (0, TEARDOWN_CUT)


#: Wall s after which a node still stopping dumps its threads' stacks (a graph kills a
#: node 20 s after its SIGINT).
STOP_DUMP_AFTER = 5.0
#: Wall s rcl's teardown of a node may take once the node's work is done (milliseconds
#: normally); the exit status of a process whose teardown was cut then.
TEARDOWN_LIMIT = 6.0
TEARDOWN_CUT = -signal.SIGALRM

#: Wall s a stopping node spends at most on the messages it had received (drain_inputs).
DRAIN_LIMIT = 2.0

#: Executor of every node script, by the TWOKPI_EXECUTOR environment variable.
EXECUTORS = ("events", "single")


def make_executor(context: rclpy.context.Context):
    """rclpy's EventsExecutor, unless TWOKPI_EXECUTOR=single asks for the classic one.

    The events executor keeps its queue in C++ instead of rebuilding a wait set in
    Python at every wake-up: it halves the graph's CPU and its sensor-to-torque latency
    (README, Performance). It is marked experimental in Jazzy, hence the way back.
    """
    choice = os.environ.get("TWOKPI_EXECUTOR", "events")
    if choice not in EXECUTORS:
        raise ConfigError(f"TWOKPI_EXECUTOR={choice!r}: expected one of {', '.join(EXECUTORS)}")
    if choice == "events":
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def drain_inputs(nodes: Sequence[Node], context: rclpy.context.Context,
                 limit: float = DRAIN_LIMIT) -> None:
    """Run the callbacks of every message the nodes have received and not yet handled,
    once told to stop, for `limit` wall seconds at most; their timers no longer fire.

    A graph stops its nodes upstream first: when the simulator has exited, its last
    measurements are in the derivator's queue (acknowledged, not yet handled), and what
    the derivator makes of them must still reach the nodes and the recorder downstream.
    Handling the queue before exiting makes that an order of exits, not a wait that a
    starved node outlasts (a bag without the graph's last /joint_states, on a machine
    with a core busy and the graph at nice 19).
    """
    for node in nodes:
        for timer in node.timers:
            timer.cancel()
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    deadline = time.monotonic() + limit
    batch_ended = False
    try:
        while time.monotonic() < deadline:
            try:
                handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0.0)
            except TimeoutException:
                # Raised at the end of each wait's batch too: only a fresh wait that
                # finds nothing means that nothing is left.
                if batch_ended:
                    return
                batch_ended = True
                continue
            except ShutdownException:
                return
            batch_ended = False
            handler()
            handler.result()  # a callback's exception, as spin_once raises it
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def flush_publishers(node: Node, timeout: float = 1.0) -> None:
    """Wait until every reliable subscriber has the node's last messages, `timeout` wall
    seconds at most in all.

    One deadline for all the publishers, not one each: a subscriber acknowledges at the
    writer's next heartbeat (Fast DDS: every 3 s, unless the graph's profile makes it 0.1 s:
    twokpi_bringup/dds.py), so a wait often runs to its end, and the simulator's stop took
    a second per stream. rclpy holds the GIL while it waits: the waits cannot overlap.
    """
    deadline = time.monotonic() + timeout
    for publisher in node.publishers:
        left = max(0.0, deadline - time.monotonic())  # 0: whether acked, without waiting
        try:
            publisher.wait_for_all_acked(Duration(seconds=left))
        except Exception:  # a best-effort or already finalised publisher has nothing to wait for
            continue


class ConfigError(ValueError):
    """A parameter value the node cannot work with: reported in one line, exit code 2."""
