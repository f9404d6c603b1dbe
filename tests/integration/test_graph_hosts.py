"""The graph split over two hosts (network namespaces) over real DDS on a veth link.

`twokpi-graph --hosts` as a user runs it: simulator and derivator on the robot host,
controllers, planner and recorder on the control host; up_hold_down through the
service (twokpi-swing on the control host), judged from the simulator's ground truth
as recorded in the control host's bag. One graph run (lockstep, about a minute) serves
the tests of this module; the link fault in real time is in test_graph_hosts_link.py.
"""

from __future__ import annotations

import ast
import json
import subprocess

import numpy as np
import pytest
from capabilities import netns_refused
from splitgraph import SplitGraph, root_links, root_routes
from twokpi.bag.reader import count_messages
from twokpi.core.kinematics import pendulum_direction
from twokpi.core.model import load_robot_model
from twokpi.nodes.runner import ended_cleanly
from twokpi_bringup import hosts as netns

pytestmark = [
    pytest.mark.ros, pytest.mark.slow,
    pytest.mark.skipif(bool(netns_refused()), reason=netns_refused()),
]

HOLD = 3.0
MEASUREMENT_TOPICS = ("/encoders", "/joint_states", "/ground_truth/joint_states")
#: Published on the robot host every 4 ms, recorded on the control host: each crossed
#: the link (and /clock, at the control instants).
ROBOT_TOPICS = MEASUREMENT_TOPICS


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hosts")
    before = root_links(), root_routes()
    graph = SplitGraph(tmp / "graph.log", "--record", "uhd", "--bag-dir", str(tmp),
                       "--timeout", "150")
    try:
        graph.wait_for(r"twokpi-graph: ready", 200.0)
        during = root_links(), root_routes()
        namespaces = {h: sorted(link["ifname"] for link in _links(graph.hosts, h))
                      for h in netns.HOSTS}
        rx0 = graph.hosts.counters(netns.CONTROL)["rx_bytes"]
        outcome = graph.swing("up_hold_down", "--hold-time", str(HOLD), "--settle", "1.5",
                              "--wait", "60")
        rx = graph.hosts.counters(netns.CONTROL)["rx_bytes"] - rx0
    finally:
        code, output = graph.stop()
    return dict(outcome=outcome, code=code, output=output, bag=tmp / "uhd", rx=rx,
                before=before, during=during, after=(root_links(), root_routes()),
                namespaces=namespaces, left=graph.hosts.exists(), log=graph.log)


def _links(hosts, host):
    return json.loads(subprocess.run(["ip", "-j", "-n", hosts.netns(host), "link", "show"],
                                     capture_output=True, text=True, check=True).stdout)


def _stamps(bag, topic) -> list[int]:
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.nodes.convert import stamp_to_ns

    return [stamp_to_ns(m.ros_msg.header.stamp)
            for m in read_ros2_messages(str(next(bag.glob("*.mcap"))), topics=[topic])]


def _mean_size(bag, topic) -> float:
    """Mean serialized size (bytes) of the messages of `topic` in the bag."""
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as handle:
        return float(np.mean([len(m.data) for _, _, m in
                              make_reader(handle).iter_messages(topics=[topic])]))


def _truth_angles_from_up(bag) -> np.ndarray:
    """The true angle of the pendulum from upright (rad) at each ground-truth sample."""
    from mcap_ros2.reader import read_ros2_messages

    model = load_robot_model()
    angles = []
    for m in read_ros2_messages(str(next(bag.glob("*.mcap"))),
                                topics=["/ground_truth/joint_states"]):
        q = np.asarray(m.ros_msg.position)
        u = pendulum_direction(model, q[:3], q[3:5])
        angles.append(np.arccos(np.clip(u[2], -1.0, 1.0)))
    return np.asarray(angles)


def test_up_hold_down_across_the_hosts_succeeds_judged_from_the_ground_truth(run):
    out = run["outcome"]
    assert out["success"], (out, run["log"])
    angles = _truth_angles_from_up(run["bag"])
    upright = angles < np.radians(2.0)
    # Longest stretch upright (samples every 4 ms): the hold and the ends of the swings.
    longest, current = 0, 0
    for up in upright:
        current = current + 1 if up else 0
        longest = max(longest, current)
    print(f"split graph: upright {longest * 0.004:.2f} s in a row; hold angle "
          f"{out['max_angle_from_up_in_hold_deg']:.2f}°; final "
          f"{np.degrees(np.pi - angles[-1]):.2f}° from hanging; wall {out['wall_time']:.1f} s")
    assert longest * 0.004 >= HOLD
    assert np.pi - angles[-1] < np.radians(2.0)


def test_the_bag_on_the_control_host_has_every_measurement(run):
    bag = run["bag"]
    counts = count_messages(bag)
    stamps = _stamps(bag, "/encoders")
    assert sorted(stamps) == [i * 4_000_000 for i in range(len(stamps))]
    assert len(stamps) * 0.004 > run["outcome"]["duration"]
    for topic in MEASUREMENT_TOPICS:
        assert counts[topic] == len(stamps), topic
    # the simulator's clock_period, one measurement after each control instant
    assert counts["/clock"] == len(stamps[1::3])


def test_the_robots_data_crossed_the_veth_link(run):
    """Not through shared memory: the control host's end of the link took in at least
    the bytes of the robot host's streams during the manoeuvre."""
    out = run["outcome"]
    instants = (out["duration"] + 1.5) / 0.004
    per_instant = sum(_mean_size(run["bag"], topic) for topic in ROBOT_TOPICS)
    print(f"veth: {run['rx'] / 1e6:.1f} MB in during the manoeuvre, the streams "
          f"{instants * per_instant / 1e6:.1f} MB")
    assert run["rx"] > instants * per_instant


def test_the_hosts_hold_only_their_loopback_and_the_link_and_the_root_namespace_is_untouched(run):
    hosts = netns.Hosts(run["output"].split("run id ")[1].split()[0])
    for host, links in run["namespaces"].items():
        assert links == ["lo", hosts.veth(host)], host
    assert run["during"] == run["before"]
    assert run["after"] == run["before"]


def test_ctrl_c_stops_every_node_cleanly_and_removes_the_hosts(run):
    assert run["code"] == 0, run["output"][-2000:]
    codes = ast.literal_eval(run["output"].split("stopped; exit codes ")[1].splitlines()[0])
    # 0, or a teardown that rcl never finished, cut once the node's work was done
    # (runner.limit_teardown, docs/faults.md): a node killed or failed is neither
    assert set(codes) == {"sim", "derivator", "pendulum_controller", "joint_controller",
                          "planner", "recorder"}, codes
    assert all(ended_cleanly(code) for code in codes.values()), codes
    assert not run["left"]
