"""twokpi-swing: trigger a manoeuvre on the running graph and report how it went; or
call its emergency stop, and reset it (the ros2 CLI is not on PyPI).

Which graph: the one on ROS_DOMAIN_ID if it is set; if not, the one twokpi graph
running on this machine (its domain lock, twokpi/rosdomain.py), said on stderr. When
no graph answers, the message names the domains the machine's graphs run on."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from twokpi.nodes.swing_client import SwingClient
from twokpi.rosdomain import held_domains

MANEUVERS = ("swing_up", "swing_down", "up_hold_down", "hold_down", "hold_up")
#: Commands that call a std_srvs/Trigger service of the joint controller instead.
TRIGGERS = {"stop": "/emergency_stop", "reset": "/reset"}


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="twokpi-swing",
        description="Call the planner's /plan service to start a manoeuvre, follow it on "
                    "/pendulum_state and print the outcome: final pendulum angle, max "
                    "|H − H^r| per phase, max joint torques. Exit code 0 if the pendulum "
                    "was held upright (and brought back down, if asked), 1 if not, 2 if "
                    "the request was refused or the graph is not running. 'stop' calls "
                    "/emergency_stop (the arm decelerates to rest, plans are refused) and "
                    "'reset' calls /reset: exit code 0 if done, 1 if refused.")
    parser.add_argument("maneuver", choices=MANEUVERS + tuple(TRIGGERS))
    parser.add_argument("--radius", type=float, default=0.0,
                        help="radius of the circle of H (m); default l_H")
    parser.add_argument("--hold-time", type=float, default=3.0,
                        help="time upright in up_hold_down, or held in hold_* (s; default 3)")
    parser.add_argument("--start-delay", type=float, default=0.0,
                        help="sim seconds before the start (default: the planner's)")
    parser.add_argument("--settle", type=float, default=1.0,
                        help="sim seconds watched after the end (default 1)")
    parser.add_argument("--wait", type=float, default=30.0,
                        help="wall seconds to wait for the /plan service, the graph's data "
                             "and each answer (default 30)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    return parser.parse_args(argv)


def run_swing(args, context, print_line=print, check=None) -> dict:
    """Request the manoeuvre and spin until its outcome is known.

    `check()`, if given, is called while waiting and may raise to end the run (the
    demo's: a node of its graph died)."""
    check = check or (lambda: None)
    client = SwingClient(context=context, settle_time=args.settle,
                         progress=None if args.json else print_line)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(client)
    try:
        if not client.client.wait_for_service(timeout_sec=args.wait):
            return {"success": False, "refused": True,
                    "message": "no /plan service: is the graph running? (twokpi-graph)"}
        if not client.wait_listening(executor.spin_once, args.wait):
            return {"success": False, "refused": True,
                    "message": "no /pendulum_state or /joint_efforts publisher within "
                               f"{args.wait:g} s: is the whole graph running?"}
        client.request(args.maneuver, args.radius, args.hold_time, args.start_delay)
        answer_by = time.monotonic() + args.wait
        while not client.done:
            executor.spin_once(timeout_sec=0.1)
            check()
            if client.response is None and time.monotonic() > answer_by:
                return {"success": False, "refused": True, "message": no_answer("/plan", args.wait)}
        return client.summary()
    finally:
        executor.remove_node(client)
        client.destroy_node()


def call_trigger(service: str, context, wait: float) -> dict:
    """Call a std_srvs/Trigger service of the graph; its answer as a summary dict."""
    node = Node("swing_trigger", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=wait):
            return {"success": False, "refused": True,
                    "message": f"no {service} service: is the graph running? (twokpi-graph)"}
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=wait)
        if not future.done():
            return {"success": False, "refused": True, "message": no_answer(service, wait)}
        return {"success": future.result().success, "message": future.result().message}
    finally:
        executor.remove_node(node)
        node.destroy_node()


def no_answer(service: str, wait: float) -> str:
    # An answer may never come (the server stalled or gone, the request or the answer
    # lost): say so rather than wait for ever.
    return (f"no answer from {service} within {wait:g} s: the request or its answer was "
            "lost, or the graph is stalled (see its /diagnostics); try again")


def format_summary(out: dict) -> str:
    if out.get("refused") or "max_position_error" not in out:
        return f"refused: {out.get('message', '')}"
    lines = [f"{out['maneuver']}: {'SUCCESS' if out['success'] else 'FAILED'}"
             + (f" ({out['message']})" if out.get("message") else "")]
    for phase, err in out["max_position_error"].items():
        lines.append(f"  max |H − H^r| in {phase:10s} {1e3 * err:7.1f} mm")
    if "max_angle_from_up_in_hold_deg" in out:
        worst = out["max_angle_from_up_in_hold_deg"]
        lines.append(f"  max angle from up while upright {worst:.2f}°")
    if "final_angle_from_down_deg" in out:
        lines.append(f"  angle from hanging at the end   {out['final_angle_from_down_deg']:.2f}°")
    if "max_abs_torque" in out:
        lines.append("  max |torque| " + ", ".join(f"{x:.2f}" for x in out["max_abs_torque"])
                     + " N·m")
    return "\n".join(lines)


def choose_graph_domain(say) -> None:
    """No ROS_DOMAIN_ID set and exactly one twokpi graph on the machine: use its domain."""
    graphs = held_domains()
    if "ROS_DOMAIN_ID" not in os.environ and len(graphs) == 1:
        (domain_id, holder), = graphs.items()
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        say(f"twokpi-swing: ROS_DOMAIN_ID={domain_id}, the domain of the twokpi graph of "
            f"pid {holder.split()[0]} (set ROS_DOMAIN_ID to choose another)")


def domain_hint() -> str:
    """Where the machine's twokpi graphs are, for a lookup that found none."""
    here = os.environ.get("ROS_DOMAIN_ID", "0 (unset)")
    graphs = {d: h for d, h in held_domains().items() if str(d) != here}
    if not graphs:
        return ""
    where = ", ".join(f"{d} (pid {h.split()[0]})" for d, h in sorted(graphs.items()))
    first = min(graphs)
    return (f"; no graph on ROS_DOMAIN_ID={here}, but twokpi graphs run on domain "
            f"{where}: export ROS_DOMAIN_ID={first}")


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    choose_graph_domain(lambda line: print(line, file=sys.stderr))
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.ALL)
    started = time.monotonic()
    try:
        if args.maneuver in TRIGGERS:
            out = call_trigger(TRIGGERS[args.maneuver], context, args.wait)
            if out.get("refused"):
                out["message"] += domain_hint()
            print(json.dumps(out, indent=2) if args.json else out["message"])
            return 2 if out.get("refused") else 0 if out["success"] else 1
        out = run_swing(args, context)
    except (KeyboardInterrupt, ExternalShutdownException):
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        context.try_shutdown()
    out["wall_time"] = time.monotonic() - started
    if out.get("refused") and out["message"].startswith("no /"):
        out["message"] += domain_hint()
    print(json.dumps(out, indent=2) if args.json else format_summary(out))
    if out.get("refused"):
        return 2
    return 0 if out["success"] else 1
