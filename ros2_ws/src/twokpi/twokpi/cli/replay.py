"""twokpi-replay: play a bag back onto the ROS graph, with /clock.

    twokpi-replay BAG [-r RATE] [--topics T ...] [-l] [--clock [HZ] | --no-clock]
                      [--start-offset S] [-d S] [--wait S] [--view [PORT]] [--ros-args ...]

The options are `ros2 bag play`'s (the older --clock-period S stays). Publishes the
recorded bytes with the recorded types and QoS, paced by the log times. /clock is
generated from the log times (by default, unlike `ros2 bag play`: the graph runs on sim
time) unless the bag recorded its own (then that one is replayed). With --view,
twokpi-view serves the replay to Foxglove meanwhile (its own process, stopped with the
replay). Ctrl-C stops cleanly. Before it exits, the replay waits up to 1 s until every
reliable subscriber has acknowledged what it published, as the graph's nodes do: exiting
right after the last publish lost a subscriber's last messages now and then.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from twokpi.bag.errors import BagError
from twokpi.bag.playback import DEFAULT_CLOCK_PERIOD, Progress
from twokpi.cli.bag_common import OneLineParser, fail
from twokpi.view import DEFAULT_HOST, DEFAULT_PORT, tcp_port

PROG = "twokpi-replay"


#: Generated /clock rate without --clock HZ: a tick per measurement (4 ms).
DEFAULT_CLOCK_HZ = 1.0 / DEFAULT_CLOCK_PERIOD


def _parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Play a rosbag2 MCAP bag onto the ROS graph.")
    p.add_argument("bag", help="bag folder (or .mcap file)")
    # ros2 bag play's options and short names.
    p.add_argument("-r", "--rate", type=float, default=1.0,
                   help="playback speed factor (default 1)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    p.add_argument("-l", "--loop", action="store_true",
                   help="play again and again until Ctrl-C (time restarts at each pass)")
    p.add_argument("--clock", nargs="?", type=float, const=DEFAULT_CLOCK_HZ, metavar="HZ",
                   help=f"publish /clock at HZ of bag time (default: yes, {DEFAULT_CLOCK_HZ:g} "
                        "Hz; a recorded /clock is replayed instead)")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="start S seconds into the bag (each pass); latched topics still get "
                        "their newest earlier message")
    p.add_argument("-d", "--delay", type=float, default=0.0, metavar="S",
                   help="sleep S seconds before playing (each pass)")
    # Our own.
    p.add_argument("--no-clock", action="store_true",
                   help="no /clock at all (a recorded /clock is dropped too)")
    p.add_argument("--clock-period", type=float, metavar="S",
                   help="bag time between generated /clock ticks (the period form of --clock)")
    p.add_argument("--wait", type=float, default=1.0, metavar="S",
                   help="wait up to S seconds for subscribers before starting (default 1)")
    p.add_argument("--view", nargs="?", type=tcp_port, const=DEFAULT_PORT, default=None,
                   metavar="PORT", help=f"serve the replay to Foxglove on ws://{DEFAULT_HOST}:PORT "
                   f"(twokpi-view; default port {DEFAULT_PORT}); with --loop it keeps serving")
    return p


def _start_view(port: int) -> subprocess.Popen:
    """twokpi-view in its own process, in this ROS environment."""
    return subprocess.Popen([sys.executable, "-m", "twokpi.nodes.view", "--port", str(port)])


def _stop_view(view: subprocess.Popen, timeout: float = 10.0) -> None:
    view.send_signal(signal.SIGINT)
    try:
        view.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        view.kill()
        view.wait()


def _clock_period(args) -> float | None:
    """Seconds between generated ticks, None for --no-clock; ValueError for a bad mix."""
    if args.no_clock and (args.clock is not None or args.clock_period is not None):
        raise ValueError("--no-clock cannot be combined with --clock or --clock-period")
    if args.clock is not None and args.clock_period is not None:
        raise ValueError("give --clock HZ or --clock-period S, not both")
    if args.no_clock:
        return None
    if args.clock_period is not None:
        if not args.clock_period > 0:
            raise ValueError(f"--clock-period must be positive, got {args.clock_period:g}")
        return args.clock_period
    hz = DEFAULT_CLOCK_HZ if args.clock is None else args.clock
    if not hz > 0:
        raise ValueError(f"--clock must be positive, got {hz:g}")
    return 1.0 / hz


def main(argv: list[str] | None = None) -> int:
    # rclpy wants the whole command line (program name first) to find --ros-args.
    argv = [PROG, *(sys.argv[1:] if argv is None else argv)]
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    from twokpi.nodes.replay import Replay
    from twokpi.nodes.runner import flush_publishers

    args = _parser().parse_args(remove_ros_args(argv)[1:])
    try:
        clock_period = _clock_period(args)
    except ValueError as exc:
        return fail(PROG, exc)
    # Ctrl-C / SIGTERM stop the playing loop; the context stays valid until the end, so
    # no publish can hit a context that is already shut down.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        replay = Replay(args.bag, rate=args.rate, topics=args.topics,
                        clock=clock_period is not None,
                        clock_period=clock_period or DEFAULT_CLOCK_PERIOD,
                        loop=args.loop, start_offset=args.start_offset, delay=args.delay)
    except BagError as exc:
        rclpy.try_shutdown()
        return fail(PROG, exc)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: replay.stop())
    view = _start_view(args.view) if args.view is not None else None
    try:
        # Give subscribers a moment to match, so the first messages are not lost.
        deadline = time.monotonic() + args.wait
        while not replay.all_matched() and time.monotonic() < deadline and replay.running():
            time.sleep(0.01)
        progress = Progress(replay.start_ns, replay.end_ns)
        replay.play(progress)
        progress.finish(replay.last_time_ns, replay.published)
    except BagError as exc:
        return fail(PROG, exc)
    finally:
        flush_publishers(replay)
        if view is not None:
            _stop_view(view)
        replay.destroy_node()
        rclpy.try_shutdown()
    return 0
