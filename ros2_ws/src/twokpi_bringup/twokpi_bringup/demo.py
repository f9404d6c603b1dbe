"""twokpi-demo: the project's main job (what `make demo` runs).

Starts the whole graph as separate processes (lockstep simulator), records it, runs
up_hold_down with the paper's parameters (paper Fig. 3: swing up, hold upright, swing
down), writes the plots beside the bag and prints a summary. Exit code 0 only if the
pendulum was held upright and brought back down.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import datetime
from pathlib import Path

from twokpi.rosenv import apply_ros_defaults

from twokpi_bringup.dds import use_graph_profile
from twokpi_bringup.domain import open_graph_domain, take_domain
from twokpi_bringup.graph import Graph
from twokpi_bringup.supervise import fail_if_dead


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="twokpi-demo",
        description="Run the paper's Fig. 3 manoeuvre (up_hold_down) on the full node graph, "
                    "record it to bags/<name>/ and plot it. Exit 0 on success.")
    parser.add_argument("--name", default=None, help="bag name (default: demo_<date>_<time>)")
    parser.add_argument("--bag-dir", type=Path, default=Path("bags"))
    parser.add_argument("--hold-time", type=float, default=3.0, help="s upright (default 3)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    apply_ros_defaults()
    args = parse_args(sys.argv[1:] if argv is None else argv)
    use_graph_profile()
    domain_id, _lock = take_domain("twokpi-demo")  # the lock lives as long as the demo
    from twokpi.cli.swing import format_summary, run_swing

    name = args.name or datetime.now().strftime("demo_%Y%m%d_%H%M%S")
    bag = args.bag_dir / name
    print(f"twokpi demo: up_hold_down ({args.hold_time:g} s upright), {args.mode} simulator, "
          f"recording to {bag}/", flush=True)
    started = time.monotonic()
    graph = Graph(mode=args.mode, record=name, bag_dir=args.bag_dir,
                  log_dir=args.bag_dir / f"{name}_logs")
    velocity_loop = graph.parameter("joint_controller", "velocity_loop")
    print(f"joint velocity loop: {velocity_loop} (joint_controller velocity_loop, "
          f"{graph.params})", flush=True)
    held = open_graph_domain("twokpi-demo", domain_id, _lock, graph)
    if held is None:
        return 2
    context = held.context
    try:
        graph.start()
        graph.wait_ready(context)
        print(f"graph ready after {time.monotonic() - started:.1f} s; node logs in "
              f"{graph.log_dir}/", flush=True)
        swing = argparse.Namespace(maneuver="up_hold_down", radius=0.0, hold_time=args.hold_time,
                                   start_delay=0.0, settle=1.5, wait=30.0, json=False)
        outcome = run_swing(swing, context, check=lambda: fail_if_dead(graph),
                            print_line=lambda line: print("  " + line, flush=True))
    except KeyboardInterrupt:
        print("interrupted: stopping the graph (the bag is closed cleanly)", file=sys.stderr)
        return 130
    except RuntimeError as err:
        print(f"twokpi-demo: {err}", file=sys.stderr)
        return 1
    finally:
        codes = graph.stop()
        context.try_shutdown()
    print(format_summary(outcome))
    report = bag_report(bag, plots=not args.no_plots)
    outcome["wall_time"] = time.monotonic() - started
    outcome["velocity_loop"] = velocity_loop
    print(f"bag: {report['path']} ({report['size_bytes'] / 1e6:.1f} MB)")
    for topic, count in sorted(report["counts"].items()):
        print(f"  {count:7d}  {topic}")
    for png in report["plots"]:
        print(f"plot: {png}")
    print(f"node exit codes: {codes}")
    print(f"joint velocity loop: {velocity_loop}")
    print(f"wall time: {outcome['wall_time']:.1f} s")
    print(f"watch it in Foxglove: .venv/bin/twokpi-replay {bag} --view --loop "
          "(README, Watch it live)")
    (bag.parent / f"{name}_summary.json").write_text(json.dumps(
        {"outcome": outcome, "bag": report, "exit_codes": codes}, indent=2, default=str))
    return 0 if outcome.get("success") else 1


def bag_report(bag: Path, plots: bool) -> dict:
    """Size, per-topic counts and (optionally) the plots of a recorded bag."""
    from twokpi.bag.reader import bag_files, count_messages

    files = bag_files(bag)
    out = {"path": str(files[0]) if files else str(bag),
           "size_bytes": sum(f.stat().st_size for f in files),
           "counts": count_messages(bag), "plots": []}
    if plots:
        from twokpi.bag.plot import plot_bag

        out["plots"] = [str(p) for p in plot_bag(bag)]
    return out
