"""Two graphs on one machine do not corrupt each other (separate processes, lockstep).

1. Two `twokpi-demo` runs started at the same time without ROS_DOMAIN_ID take a free
   domain each: both succeed, and each bag holds only its own graph's messages (one
   /clock timeline, every measurement once).
2. With ROS_DOMAIN_ID forced to one domain: a second `twokpi-graph` exits 2, refused by
   the first one's graph lock, naming the domain and the holder; a second `twokpi-sim`
   started by hand exits 2 too (by discovery: the graph's nodes take no node lock); the
   first graph's swing-up then succeeds (judged from its data).
3. On a domain set by hand, where no lock can tell (a simulator of a graph started by
   `ros2 launch` holds none): the graph finds the simulator by discovery and exits 2.
4. A simulator started by hand holds its name's lock: a second one, and a graph, on its
   domain exit 2 naming it, and it runs on.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from twokpi.nodes.runner import IN_GRAPH, ended_cleanly
from twokpi.rosdomain import CLAIMED_ENV

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BIN = Path(sys.executable).parent


def _stamps(bag: Path, topic: str) -> list[int]:
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.nodes.convert import stamp_to_ns

    out = []
    for m in read_ros2_messages(str(next(bag.glob("*.mcap"))), topics=[topic]):
        stamp = m.ros_msg.clock if topic == "/clock" else m.ros_msg.header.stamp
        out.append(stamp_to_ns(stamp))
    return out


def test_two_demos_at_once_without_a_domain_each_keep_to_their_own(tmp_path, ros_env):
    env = {k: v for k, v in ros_env.items() if k != "ROS_DOMAIN_ID"}
    demos = [subprocess.Popen([str(BIN / "twokpi-demo"), "--name", name, "--bag-dir",
                               str(tmp_path), "--hold-time", "1", "--no-plots"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for name in ("first", "second")]
    outputs = [d.communicate(timeout=400)[0] for d in demos]
    domains = [re.search(r"ROS_DOMAIN_ID=(\d+): use it", out) for out in outputs]
    assert all(domains), outputs
    assert domains[0].group(1) != domains[1].group(1)
    for demo, out, name in zip(demos, outputs, ("first", "second")):
        assert demo.returncode == 0, out
        summary = json.loads((tmp_path / f"{name}_summary.json").read_text())
        assert summary["outcome"]["success"], summary["outcome"]
        bag = tmp_path / name
        clock = _stamps(bag, "/clock")
        assert clock == sorted(set(clock)), "two /clock timelines in one bag"
        encoders = _stamps(bag, "/encoders")
        assert sorted(encoders) == [i * 4_000_000 for i in range(len(encoders))], \
            "measurements of two simulators in one bag"
        efforts = _stamps(bag, "/joint_efforts")
        assert len(efforts) == len(set(efforts)), "two joint controllers in one bag"


def test_a_second_graph_or_simulator_on_a_busy_domain_exits_2_and_the_first_runs_on(ros_env):
    first = subprocess.Popen([str(BIN / "twokpi-graph")], env=ros_env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        assert "twokpi-graph: ready" in _read_until(first, "twokpi-graph: ready")
        domain = ros_env["ROS_DOMAIN_ID"]
        started = time.monotonic()
        second = subprocess.run([str(BIN / "twokpi-graph"), "--verbose"], env=ros_env,
                                text=True, capture_output=True, timeout=60)
        refused_after = time.monotonic() - started
        print(f"second graph refused after {refused_after:.1f} s: {second.stderr.strip()}")
        assert second.returncode == 2, second.stderr
        assert f"ROS_DOMAIN_ID={domain} already has a twokpi graph" in second.stderr
        assert f"pid {first.pid} holds its lock" in second.stderr
        assert "export ROS_DOMAIN_ID" in second.stderr
        # The lock answers before rclpy starts: no discovery wait (presence.DISCOVERY_WAIT)
        # in it, as its phases say (judged from them, not from the time, which a starved
        # start stretches: 4.8 s once, one core busy and the suite at nice 19)
        assert f"domain {domain} taken" in second.stderr, second.stderr
        assert "rclpy initialised" not in second.stderr, second.stderr
        sim = subprocess.run([str(BIN / "twokpi-sim")], env=ros_env, text=True,
                             capture_output=True, timeout=60)
        assert sim.returncode == 2, sim.stderr
        assert "a node named 'sim' is already on the graph" in sim.stderr
        assert "Traceback" not in sim.stderr + second.stderr
        swing = subprocess.run([str(BIN / "twokpi-swing"), "swing_up", "--json"], env=ros_env,
                               text=True, capture_output=True, timeout=120)
        outcome = json.loads(swing.stdout)
        assert swing.returncode == 0 and outcome["success"], outcome
        assert first.poll() is None
    finally:
        first.send_signal(signal.SIGINT)
        out = first.communicate(timeout=60)[0]
    assert first.returncode == 0, out
    assert "NODE DIED" not in out


def test_a_graph_on_a_domain_set_by_hand_finds_a_lockless_simulator_by_discovery(ros_env):
    env = {k: v for k, v in ros_env.items() if k != CLAIMED_ENV}  # as set by hand
    # Started as a graph's node (IN_GRAPH): no node lock, as one `ros2 launch` started.
    sim = subprocess.Popen([str(BIN / "twokpi-sim")], env={**env, IN_GRAPH: "1"},
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert "plant ready" in _read_until(sim, "plant ready")
        graph = subprocess.run([str(BIN / "twokpi-graph")], env=env, text=True,
                               capture_output=True, timeout=60)
        assert graph.returncode == 2, graph.stderr
        domain = env["ROS_DOMAIN_ID"]
        # whichever discovery showed first: its node name or its /clock publisher
        assert re.search(rf"ROS_DOMAIN_ID={domain} already has a twokpi graph "
                         r"\((node sim|a /clock publisher)", graph.stderr), graph.stderr
        assert "Traceback" not in graph.stderr
        assert sim.poll() is None  # the probe only listened
    finally:
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=60)


def test_a_node_started_by_hand_holds_its_name_on_its_domain(ros_env):
    sim = subprocess.Popen([str(BIN / "twokpi-sim")], env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    try:
        assert "plant ready" in _read_until(sim, "plant ready")
        second = subprocess.run([str(BIN / "twokpi-sim")], env=ros_env, text=True,
                                capture_output=True, timeout=60)
        assert second.returncode == 2, second.stderr
        assert (f"a node named 'sim' is already on the graph (ROS_DOMAIN_ID="
                f"{ros_env['ROS_DOMAIN_ID']}; seen by pid {sim.pid} of this machine)"
                in second.stderr)
        graph = subprocess.run([str(BIN / "twokpi-graph")], env=ros_env, text=True,
                               capture_output=True, timeout=60)
        assert graph.returncode == 2, graph.stderr
        assert f"node sim (pid {sim.pid} holds its lock)" in graph.stderr
        assert "Traceback" not in second.stderr + graph.stderr
        assert sim.poll() is None
    finally:
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=60)
    assert ended_cleanly(sim.returncode)


def _read_until(proc: subprocess.Popen, text: str) -> str:
    """Lines of `proc`'s output up to the one holding `text` (or its end)."""
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if text in line:
            break
    return "".join(seen)
