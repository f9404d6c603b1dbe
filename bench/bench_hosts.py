"""Lockstep speed and real-time latency with the graph split over two hosts, beside loopback.

The same graph twice in one run: first on one loopback (the usual twokpi-graph), then
split over two hosts made as network namespaces linked by a veth pair
(twokpi_bringup/hosts.py: simulator and derivator on the robot host, the rest on the
control host, DDS over UDP on the link). For each:
- lockstep: up_hold_down (3 s upright): simulated seconds per wall second over the
  manoeuvre (the effort commands' stamps against their arrival);
- realtime: swing_up then --hold s upright: the simulator's sensor-to-torque latency
  (wall time from publishing a control instant's measurement to applying the command
  stamped with it: on the split graph it crosses the link twice) and missed instants;
- round trip: one small message (EncoderState) every 12 ms to an echo node and back,
  the echo on the same host (loopback) or on the robot host (veth): what the link
  itself costs, apart from the graph.
The veth half runs the measuring process on the control host; it needs root.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import benchlib

NAME = "hosts"
LOCKSTEP_HOLD = 3.0


#: The echo node: /ping back on /pong, counts + 1.
#: Spun as the node scripts are (runner.spin_node): SIGINT stops it between callbacks.
ECHO = """
import sys
from rclpy.node import Node
from twokpi.nodes.runner import spin_node
from twokpi_interfaces.msg import EncoderState
def make(context):
    node = Node("echo", context=context)
    pong = node.create_publisher(EncoderState, "/pong", 10)
    node.create_subscription(EncoderState, "/ping", lambda m: pong.publish(
        EncoderState(count=[c + 1 for c in m.count])), 10)
    print("echo ready", flush=True)
    return node
sys.exit(spin_node(make, ["echo"]))
"""


def round_trip(hosts, seconds: float) -> dict:
    """Round-trip times (s) of /ping -> echo -> /pong, the echo on the robot host
    (hosts) or beside this process (None)."""
    import time

    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from twokpi_interfaces.msg import EncoderState

    if hosts is None:
        cmd, env = [sys.executable, "-c", ECHO], dict(os.environ)
    else:
        from twokpi_bringup.hosts import ROBOT

        cmd, env = hosts.prefix(ROBOT) + [sys.executable, "-c", ECHO], hosts.env(ROBOT)
    echo = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = Node("pinger", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    sent, rtt = {}, []
    try:
        assert echo.stdout.readline().strip() == "echo ready"
        ping = node.create_publisher(EncoderState, "/ping", 10)

        def on_pong(msg: EncoderState) -> None:
            t_sent = sent.pop(msg.count[0] - 1, None)
            if t_sent is not None:
                rtt.append(time.monotonic() - t_sent)
        node.create_subscription(EncoderState, "/pong", on_pong, 10)
        k = 0

        def tick():
            nonlocal k
            k += 1
            sent[k] = time.monotonic()
            ping.publish(EncoderState(count=[k, 0, 0]))

        until = time.monotonic() + 30.0
        while not (ping.get_subscription_count() and node.count_publishers("/pong")):
            if time.monotonic() > until:
                raise RuntimeError("the echo node did not match within 30 s")
            executor.spin_once(timeout_sec=0.05)
        node.create_timer(0.012, tick)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        echo.send_signal(signal.SIGINT)
        echo.wait()
    r = np.asarray(rtt[10:])  # after the first few (matching, caches)
    return {"n": int(r.size), "p50": float(np.percentile(r, 50)),
            "p99": float(np.percentile(r, 99)), "max": float(r.max()),
            "lost": len(sent)}


def measure(hosts, hold: float, rtt_s: float) -> dict:
    from graphlib import run_on_graph

    rtt = round_trip(hosts, rtt_s)
    lock = run_on_graph("lockstep", "up_hold_down", LOCKSTEP_HOLD, 1.0, hosts=hosts)
    rt = run_on_graph("realtime", "swing_up", 0.0, hold, hosts=hosts)
    timing = rt.sim_timing()
    return {
        "round_trip_s": rtt,
        "lockstep": {"success": bool(lock.outcome.get("success")),
                     "sim_per_wall": lock.sim_rate(), "wall_s": lock.wall_s,
                     "machine_during_run": lock.machine},
        "realtime": {"success": bool(rt.outcome.get("success")), "hold_s": hold,
                     "latency_s": timing.get("latency_s", {}),
                     "missed_control_instants": timing.get("missed_control_instants"),
                     "control_instants": timing.get("control_instants"),
                     "machine_during_run": rt.machine},
    }


def _on_hosts(args, hold: float) -> dict:
    """The split half: this script again, on the control host of a fresh set of hosts."""
    from twokpi_bringup import hosts as netns

    with netns.Hosts() as hosts, tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "veth.json"
        cmd = hosts.prefix(netns.CONTROL) + [sys.executable, __file__, "--in-hosts",
                                             hosts.run_id, "--out", str(out),
                                             "--hold", str(hold)] + (
                                                 ["--smoke"] if args.smoke else [])
        subprocess.run(cmd, env=hosts.env(netns.CONTROL), check=True)
        return json.loads(out.read_text())


def main(argv=None) -> int:
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--hold", type=float, default=20.0,
                   help="realtime: s upright after the swing-up (default 20)")
    p.add_argument("--in-hosts", help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    hold = 1.0 if args.smoke else args.hold
    rtt_s = 2.0 if args.smoke else 10.0
    benchlib.ros_environment()
    if args.in_hosts:  # the split half, on the control host
        from twokpi_bringup import hosts as netns

        args.out.write_text(json.dumps(measure(netns.Hosts(args.in_hosts), hold, rtt_s),
                                       default=benchlib._jsonable))
        return 0
    if os.geteuid() != 0:
        print("bench/bench_hosts.py: the split half needs root (network namespaces)",
              file=sys.stderr)
        return 2
    results = {"loopback": measure(None, hold, rtt_s), "veth": _on_hosts(args, hold)}
    path = benchlib.write_results(NAME, args, results)
    ms = lambda x: f"{1e3 * x:.2f}" if x is not None else "-"  # noqa: E731
    rows = []
    for name, r in results.items():
        lat = r["realtime"]["latency_s"]
        rows.append((name, f"{r['lockstep']['sim_per_wall']:.2f}",
                     "yes" if r["lockstep"]["success"] else "NO",
                     ms(lat.get("p50")), ms(lat.get("p99")), ms(lat.get("max")),
                     f"{r['realtime']['missed_control_instants']} of "
                     f"{r['realtime']['control_instants']}",
                     "yes" if r["realtime"]["success"] else "NO"))
    print(benchlib.table(("graph", "lockstep sim s / wall s", "held", "latency p50 (ms)",
                          "p99", "max", "missed instants", "held (rt)"), rows))
    print(benchlib.table(("round trip (ms)", "p50", "p99", "max", "lost"), [
        (name, ms(r["round_trip_s"]["p50"]), ms(r["round_trip_s"]["p99"]),
         ms(r["round_trip_s"]["max"]), r["round_trip_s"]["lost"])
        for name, r in results.items()]))
    for name, r in results.items():
        for mode in ("lockstep", "realtime"):
            print(f"{name} {mode}: ", end="")
            benchlib.print_machine_load(r[mode]["machine_during_run"])
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
