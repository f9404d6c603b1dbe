"""One hop of the control chain: a JointState ping-pong between two processes at 250 Hz.

The floor the chain is built on. A ping process publishes a sensor_msgs/JointState of
the robot's 5 joints (positions and velocities) every 4 ms on /hop/ping, an echo process
reads it and answers with the same values on /hop/pong, both on rclpy's EventsExecutor
over Fast DDS on loopback, reliable, as the chain's streams. Two ways, one after the
other in the same run:
- objects: message objects both ways (the fields read into numpy and a refilled
  JointState published), as the chain's nodes did before;
- bytes: raw subscriptions and serialized CDR written and read in place
  (twokpi.wire), as the chain's nodes do now.
Printed: the round trip's p50 / p99 / max (wall), and the CPU each side spends per
message (its publish and its delivery; every thread of the process, from
/proc/<pid>/task/*/schedstat: the scheduler's exact run time), with the machine's other
work during the run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import benchlib

NAME = "hop"
PERIOD = 0.004
MODES = ("objects", "bytes")


def run_time_s(pid: int) -> float:
    """CPU seconds every thread of `pid` has run (exact: the scheduler's own account)."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[0])
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended meanwhile
    return total / 1e9


def _endpoints(mode: str, node, on_message):
    """(publish(values) for one outgoing message, the subscription) of one side."""
    import numpy as np
    from sensor_msgs.msg import JointState
    from twokpi.core.model import load_robot_model
    from twokpi.nodes.convert import JointStateOut
    from twokpi.nodes.qos import STREAM
    from twokpi.wire.joint_state import JointStateWire

    names = load_robot_model().joint_names
    ping = node.get_name() == "hop_ping"
    out_topic, in_topic = ("/hop/ping", "/hop/pong") if ping else ("/hop/pong", "/hop/ping")
    pub = node.create_publisher(JointState, out_topic, STREAM)
    if mode == "bytes":
        wire = JointStateWire(names, ("position", "velocity"))

        def publish(stamp_ns, q, qd):
            pub.publish(wire.write(stamp_ns, position=q, velocity=qd))

        def received(data):
            stamp_ns, (q, qd) = wire.read(data)
            on_message(stamp_ns, q, qd)
        sub = node.create_subscription(JointState, in_topic, received, STREAM, raw=True)
    else:
        out = JointStateOut(names)

        def publish(stamp_ns, q, qd):
            pub.publish(out.fill(stamp_ns, position=q, velocity=qd))

        def received(msg):
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            on_message(stamp_ns, np.asarray(msg.position, float), np.asarray(msg.velocity, float))
        sub = node.create_subscription(JointState, in_topic, received, STREAM)
    return publish, pub, sub


def echo(mode: str) -> int:
    """The echo side: answer every ping with its values, until stdin closes."""
    import threading

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = Node("hop_echo", context=context)
    publish = _endpoints(mode, node, lambda stamp_ns, q, qd: publish(stamp_ns, q, qd))[0]
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    print("echo up", flush=True)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    context.try_shutdown()
    return 0


def ping(mode: str, count: int) -> dict:
    """`count` round trips at 250 Hz against an echo process; the figures."""
    import numpy as np
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    proc = subprocess.Popen([sys.executable, __file__, "--echo", mode], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "echo up"
        context = rclpy.context.Context()
        rclpy.init(context=context)
        node = Node("hop_ping", context=context)
        got: list[int] = []
        publish, pub, sub = _endpoints(mode, node, lambda stamp_ns, q, qd: got.append(stamp_ns))
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while not (pub.get_subscription_count() and sub.get_publisher_count()):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("the echo process never matched")
        q = np.linspace(-1.0, 1.0, 5)
        rtt, lost = [], 0
        machine_before = benchlib.machine_cpu()
        cpu_before = run_time_s(os.getpid()), run_time_s(proc.pid)
        start = time.monotonic()
        for i in range(count):
            due = start + i * PERIOD
            time.sleep(max(0.0, due - time.monotonic()))
            t0 = time.monotonic()
            publish(i, q, -q)
            while not got or got[-1] != i:
                executor.spin_once(timeout_sec=PERIOD)
                if time.monotonic() - t0 > 1.0:
                    lost += 1
                    break
            else:
                rtt.append(time.monotonic() - t0)
        wall = time.monotonic() - start
        cpu_after = run_time_s(os.getpid()), run_time_s(proc.pid)
        machine_after = benchlib.machine_cpu()
        node.destroy_node()
        context.try_shutdown()
    finally:
        proc.stdin.close()
        proc.wait(timeout=20)
    ours = sum(cpu_after) - sum(cpu_before)
    r = np.asarray(rtt)
    return {"round_trips": len(rtt), "lost": lost, "wall_s": wall,
            "round_trip_s": {"p50": float(np.percentile(r, 50)), "p99": float(np.percentile(r, 99)),
                             "max": float(r.max())},
            "cpu_per_message_s": {"ping": (cpu_after[0] - cpu_before[0]) / count,
                                   "echo": (cpu_after[1] - cpu_before[1]) / count},
            "machine": benchlib.machine_load(machine_before, machine_after, wall, ours / wall)}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--echo"]:
        return echo(argv[1])
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--count", type=int, default=2500, help="round trips per way (default "
                   "2500: 10 s at 250 Hz)")
    args = p.parse_args(argv)
    if args.count < 10:
        p.error("--count must be at least 10")
    benchlib.ros_environment()
    count = 50 if args.smoke else args.count
    results = {mode: ping(mode, count) for mode in MODES}
    path = benchlib.write_results(NAME, args, results)
    print(f"JointState (5 joints) ping-pong at 250 Hz, EventsExecutor, {count} round trips each")
    print(benchlib.table(
        ("way", "round trip p50 ms", "p99 ms", "max ms", "CPU per message ping µs", "echo µs",
         "lost"),
        [(mode, r["round_trip_s"]["p50"] * 1e3, r["round_trip_s"]["p99"] * 1e3,
          r["round_trip_s"]["max"] * 1e3, r["cpu_per_message_s"]["ping"] * 1e6,
          r["cpu_per_message_s"]["echo"] * 1e6, r["lost"]) for mode, r in results.items()]))
    for mode, r in results.items():
        print(f"{mode}: ", end="")
        benchlib.print_machine_load(r["machine"])
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
