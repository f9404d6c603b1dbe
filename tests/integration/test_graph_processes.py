"""The graph as separate processes: up_hold_down through the service, recorded to a bag.

One graph run serves every test of this module (it takes about 20 s): the outcome is
judged from the pendulum controller's data, and the bag is checked with the readers a
user has (rosbags, mcap-ros2-support) against the counts the nodes published. The run
also serves the graph with twokpi-view: a misbehaving Foxglove client, then a real one
that watches the whole manoeuvre (tests/support/foxclient.py).
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import threading
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import rclpy
from foxclient import FoxClient
from twokpi.bag.reader import count_messages
from twokpi.cli.swing import run_swing
from twokpi.nodes.runner import ended_cleanly
from twokpi_bringup.graph import Graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONTROL_TOPICS = ("/joint_velocity_setpoint", "/joint_efforts", "/pendulum_state")
MEASUREMENT_TOPICS = ("/encoders", "/joint_states", "/ground_truth/joint_states")


VIEWED = ("/tf", "/tf_static", "/robot_description", "/joint_states", "/pendulum_state",
          "/diagnostics", "/clock")


STARTUP = 90.0  # s: the graph's start-up, as wait_ready allows


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ViewWatcher(threading.Thread):
    """Two clients of the view, started with the graph: one misbehaves and vanishes
    mid-stream, the other watches until `stop`.

    `watching` is set once both are subscribed and have the latched topics, which exist
    before physics starts, so the lockstep simulator does not run idle waiting for them.
    """

    def __init__(self, url: str):
        super().__init__(daemon=True)
        self.url = url
        self.watching, self.stop = threading.Event(), threading.Event()
        self.bad = self.good = self.error = None

    def run(self):
        try:
            with FoxClient(self.url, timeout=STARTUP) as bad, \
                    FoxClient(self.url, timeout=STARTUP) as good:
                self.bad, self.good = bad, good
                self._misbehave(bad)
                assert good.pump(lambda r: set(VIEWED) <= set(r.channels), timeout=STARTUP)
                good.subscribe(*VIEWED)
                assert good.pump(lambda r: {"/robot_description", "/tf_static"}
                                 <= set(r.messages), timeout=STARTUP)
                self.watching.set()
                assert bad.pump(lambda r: r.messages.get("/joint_states"), timeout=STARTUP)
                bad.abort()  # mid-stream
                good.pump(lambda r: self.stop.is_set(), timeout=600)
        except Exception as exc:  # reported by the tests, not lost in the thread
            self.error = exc
            self.watching.set()

    @staticmethod
    def _misbehave(bad):
        assert bad.pump(lambda r: "/joint_states" in r.channels, timeout=STARTUP)
        bad.ws.send(b"\xff\x00garbage")
        bad.ws.send("{not json")
        bad.send_json({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]})
        bad.send_json({"op": "unsubscribe", "subscriptionIds": [4242]})
        bad.subscribe("/joint_states")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    bags = tmp_path_factory.mktemp("bags")
    port = _free_port()
    graph = Graph(mode="lockstep", record="uhd", bag_dir=bags, log_dir=bags / "logs",
                  view_port=port)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    watcher = ViewWatcher(f"ws://127.0.0.1:{port}")
    try:
        graph.start()
        watcher.start()
        graph.wait_ready(context, timeout=STARTUP)
        ports = {name: _shm_ports(p.pid) for name, p in graph.procs.items()}
        ports["the test"] = _shm_ports(os.getpid())
        shares = {name: _cpu_share(p.pid) for name, p in graph.procs.items()}
        assert watcher.watching.wait(timeout=STARTUP)
        args = argparse.Namespace(maneuver="up_hold_down", radius=0.0, hold_time=3.0,
                                  start_delay=0.0, settle=1.5, wait=30.0, json=True)
        outcome = run_swing(args, context)
    finally:
        watcher.stop.set()
        watcher.join(timeout=30.0)
        codes = graph.stop()
        context.try_shutdown()
    return outcome, codes, bags / "uhd", bags / "logs", shares, ports, watcher


def _cpu_share(pid: int) -> tuple[str, int, bool]:
    """What the kernel shares CPU time by for process `pid`: its autogroup (its session's,
    where autogroups are on) and its nice; and whether it leads a process group."""
    try:
        # Empty for the processes of a session that init's own descends from (no setsid
        # on the way, as in a CI runner's): they share init's default autogroup.
        autogroup = (Path(f"/proc/{pid}/autogroup").read_text().split() or ["default"])[0]
    except OSError:  # a kernel without autogroups: its session stands for it
        autogroup = f"session {os.getsid(pid)}"
    return autogroup, os.getpriority(os.PRIO_PROCESS, pid), os.getpgid(pid) == pid


def _shm_ports(pid: int) -> list[str]:
    """The Fast DDS shared-memory ports process `pid` has mapped."""
    with open(f"/proc/{pid}/maps") as maps:
        return sorted({line.split()[-1] for line in maps if "/dev/shm/fastrtps_port" in line})


def test_up_hold_down_succeeds_judged_from_the_data(run):
    outcome, *_ = run
    assert outcome["success"], outcome
    assert outcome["max_angle_from_up_in_hold_deg"] < 2.0
    assert outcome["final_angle_from_down_deg"] < 2.0
    assert set(outcome["max_position_error"]) == {"swing_up", "hold_up", "swing_down", "after"}
    assert outcome["samples"] * 0.012 == pytest.approx(outcome["duration"] + 1.5, abs=0.1)


def test_every_node_exits_cleanly_on_sigint(run):
    _, codes, _, logs, *_ = run
    assert all(ended_cleanly(c) for c in codes.values()), (codes, sorted(logs.iterdir()))
    assert len(codes) == 7


def test_every_node_shares_the_cpu_as_the_graph_does_in_a_process_group_of_its_own(run):
    """A graph started with `nice` (make test's part 2) runs its nodes niced: the nodes
    are in the graph's autogroup, not each in a session of its own, whose fair share of
    the CPU no nice would lower; a terminal's Ctrl-C reaches the graph alone."""
    _, _, _, _, shares, *_ = run
    own = _cpu_share(os.getpid())[:2]
    assert len(shares) == 7 and shares == {name: (*own, True) for name in shares}, (own, shares)


def test_no_process_of_the_graph_receives_through_shared_memory(run):
    """The graph's profile (twokpi_bringup/dds.py): every process receives over UDP, so
    none has a shared-memory port another would open (docs/faults.md)."""
    *_, ports, _ = run
    assert len(ports) == 8 and ports == {name: [] for name in ports}, ports


def _stamps(bag, topic):
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.nodes.convert import stamp_to_ns

    # Sorted: messages stamped with the same receive (log) time may be read back in
    # either order; completeness is what is checked here, order by the replay test.
    return sorted(stamp_to_ns(m.ros_msg.header.stamp) for m in
                  read_ros2_messages(str(next(bag.glob("*.mcap"))), topics=[topic]))


def _stamps_clock(bag):
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.nodes.convert import stamp_to_ns

    return sorted(stamp_to_ns(m.ros_msg.clock) for m in
                  read_ros2_messages(str(next(bag.glob("*.mcap"))), topics=["/clock"]))


def test_bag_holds_every_instant_of_every_node_output(run):
    """Nothing the nodes published is missing from the bag.

    Measurements: every 4 ms from t = 0 to the end, on all three topics; /clock every
    control period, one measurement after each control instant (the simulator's
    clock_period), with ground truth (the recorder
    subscribes to it, so the simulator publishes it). Efforts: every
    control instant (the joint controller holds the arm on its own before the first
    set-point). Set-points: every control instant from the first one the pendulum
    controller saw (its subscription matches a few instants after physics starts) to
    the end; pendulum states the same from the instant their writer matched the
    recorder's reader (a writer matches each reader on its own: /pendulum_state's came
    192 ms after the set-points' once, one core busy; before it no reader had them).
    """
    _, _, bag, *_ = run
    counts = count_messages(bag)
    measurements = _stamps(bag, "/encoders")
    assert measurements == [i * 4_000_000 for i in range(len(measurements))]
    for topic in MEASUREMENT_TOPICS:
        assert counts[topic] == len(measurements), topic
    assert _stamps(bag, "/joint_states") == measurements
    control = measurements[::3]
    assert _stamps_clock(bag) == measurements[1::3]
    assert _stamps(bag, "/joint_efforts") == control
    setpoints = _stamps(bag, "/joint_velocity_setpoint")
    assert setpoints[0] < 1_000_000_000
    assert setpoints == [t for t in control if t >= setpoints[0]]
    states = _stamps(bag, "/pendulum_state")
    assert states[0] < 1_000_000_000
    assert states == [t for t in setpoints if t >= states[0]]
    assert counts["/reference"] == 1
    assert counts["/robot_description"] == 1


def test_bag_opens_with_rosbags_and_every_message_decodes(run):
    from rosbags.highlevel import AnyReader

    _, _, bag, *_ = run
    expected = count_messages(bag)
    seen: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
    assert seen == {t: n for t, n in expected.items() if n}


def test_bag_opens_with_mcap_ros2_and_every_message_decodes(run):
    from mcap_ros2.reader import read_ros2_messages

    _, _, bag, *_ = run
    expected = count_messages(bag)
    seen: dict[str, int] = {}
    last_state = None
    for item in read_ros2_messages(str(next(bag.glob("*.mcap")))):
        seen[item.channel.topic] = seen.get(item.channel.topic, 0) + 1
        if item.channel.topic == "/pendulum_state":
            last_state = item.ros_msg
    assert seen == {t: n for t, n in expected.items() if n}
    assert math.pi - last_state.angle_from_up < math.radians(2.0)


def test_bag_frame_ids_are_frames_never_node_names(run):
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.core.model import load_robot_model
    from twokpi.core.tf_tree import WORLD

    _, _, bag, *_ = run
    frames = {WORLD, *load_robot_model().links}
    nodes = {"sim", "derivator", "pendulum_controller", "joint_controller", "planner",
             "recorder"}
    seen: dict[str, set[str]] = {}
    for item in read_ros2_messages(str(next(bag.glob("*.mcap")))):
        header = getattr(item.ros_msg, "header", None)
        if header is not None:
            seen.setdefault(item.channel.topic, set()).add(header.frame_id)
    assert not {t: ids for t, ids in seen.items() if ids & nodes}
    assert all(ids <= frames | {""} for ids in seen.values()), seen
    for topic in ("/encoders", "/joint_states", "/joint_velocity_setpoint", "/joint_efforts"):
        assert seen[topic] == {""}, topic
    assert seen["/pendulum_state"] == {WORLD}


def test_replayed_bag_reproduces_the_recorded_joint_states_with_clock(run, executor):
    """twokpi-replay's node puts the recorded /joint_states back on a graph, in order."""
    import threading

    from mcap_ros2.reader import read_ros2_messages
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from twokpi.nodes.qos import STREAM
    from twokpi.nodes.replay import Replay

    _, _, bag, *_ = run
    recorded = [(tuple(m.ros_msg.position), tuple(m.ros_msg.velocity), m.ros_msg.header.stamp.sec,
                 m.ros_msg.header.stamp.nanosec)
                for m in read_ros2_messages(str(next(bag.glob("*.mcap"))),
                                            topics=["/joint_states"])]
    listener = executor.add(Node("replay_listener", context=executor.context))
    got, clocks = [], []
    listener.create_subscription(
        JointState, "/joint_states",
        lambda m: got.append((tuple(m.position), tuple(m.velocity), m.header.stamp.sec,
                              m.header.stamp.nanosec)), STREAM)
    listener.create_subscription(Clock, "/clock", clocks.append, STREAM)
    # At the recorded rate: the streams keep the last 1000 samples, so a listener held up
    # by a loaded machine loses none unless it stalls for 4 s (at 8x it lost some at 0.5 s).
    replay = executor.add(Replay(bag, rate=1.0, topics=["/joint_states", "/clock"],
                                 context=executor.context))
    assert executor.spin_until(lambda: replay.all_matched(["/joint_states", "/clock"]))
    player = threading.Thread(target=replay.play)
    player.start()
    try:
        assert executor.spin_until(lambda: len(got) == len(recorded), timeout=60.0)
    finally:
        player.join(timeout=30)
    assert got == recorded
    recorded_clock = _stamps_clock(bag)
    assert executor.spin_until(lambda: len(clocks) >= len(recorded_clock))
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert stamps == sorted(stamps) and stamps[-1] == recorded_clock[-1]


def _urdf_joints():
    from twokpi.core.model import load_robot_model

    root = ET.fromstring(load_robot_model().urdf_text)
    return {j.find("child").get("link"): (j.find("parent").get("link"), j.get("type"))
            for j in root.findall("joint")}


def test_bag_tf_tree_is_the_urdfs(run):
    """Each child's parent is its URDF parent; fixed joints only on /tf_static."""
    from mcap_ros2.reader import read_ros2_messages
    from twokpi.nodes.convert import stamp_to_ns

    _, _, bag, *_ = run
    parents: dict[str, dict[str, set]] = {"/tf": {}, "/tf_static": {}}
    stamps = []
    for item in read_ros2_messages(str(next(bag.glob("*.mcap"))), topics=list(parents)):
        for tf in item.ros_msg.transforms:
            parents[item.channel.topic].setdefault(tf.child_frame_id, set()).add(
                tf.header.frame_id)
            if item.channel.topic == "/tf":
                stamps.append(stamp_to_ns(tf.header.stamp))
    urdf = _urdf_joints()
    assert parents["/tf"] == {c: {p} for c, (p, kind) in urdf.items() if kind != "fixed"}
    assert parents["/tf_static"] == {"base_link": {"world"}, **{
        c: {p} for c, (p, kind) in urdf.items() if kind == "fixed"}}
    # Stamped with measurement instants (every 4 ms), at the graph's tf_period (40 ms).
    assert stamps and all(s % 40_000_000 == 0 for s in stamps)


def test_a_misbehaving_client_got_answers_and_left(run):
    *_, watcher = run
    assert watcher.error is None, watcher.error
    messages = [s["message"] for s in watcher.bad.received.statuses]
    assert any("99999" in m for m in messages), messages
    assert len(messages) >= 3, messages


def test_view_advertises_the_graph_with_full_ros2msg_schemas(run):
    *_, watcher = run
    assert watcher.error is None, watcher.error
    channels = watcher.good.received.channels
    for topic in VIEWED:
        assert channels[topic]["encoding"] == "cdr", topic
        assert channels[topic]["schemaEncoding"] == "ros2msg", topic
    assert channels["/pendulum_state"]["schemaName"] == "twokpi_interfaces/msg/PendulumState"
    # The complete definition: the dependencies follow, as in the bags.
    assert "MSG: std_msgs/Header" in channels["/pendulum_state"]["schema"]


def test_view_streams_decodable_moving_data_and_latched_topics(run):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage
    from twokpi.bag.stamping import clock_ns
    from twokpi.core.model import load_robot_model
    from twokpi_interfaces.msg import PendulumState

    *_, watcher = run
    assert watcher.error is None, watcher.error
    got = watcher.good.received
    states = [deserialize_message(d, JointState) for _, d in got.messages["/joint_states"]]
    theta2 = [s.position[1] for s in states]
    assert max(theta2) - min(theta2) > 0.1
    pendulum = [deserialize_message(d, PendulumState).angle_from_up
                for _, d in got.messages["/pendulum_state"]]
    assert max(pendulum) > math.radians(170) and min(pendulum) < math.radians(2)
    # Log times are the sim time of arrival: a /clock message is dated by itself, the
    # others by the last /clock before them; the server's time is /clock too.
    clocks = [(t, clock_ns(d)) for t, d in got.messages["/clock"]]
    assert all(log_time == value for log_time, value in clocks)
    logged = [t for t, _ in got.messages["/joint_states"]]
    assert logged == sorted(logged) and logged[-1] - logged[0] > 5e9  # the manoeuvre
    # Sim instants (every 4 ms), not wall time.
    assert all(t % 4_000_000 == 0 for t in logged + got.times)
    assert got.times == sorted(got.times) and got.times[-1] > got.times[0]
    # Latched topics reached the client that subscribed after they were published, once.
    assert len(got.messages["/robot_description"]) == 1
    description = deserialize_message(got.messages["/robot_description"][0][1], String)
    assert description.data == load_robot_model().urdf_text
    static = deserialize_message(got.messages["/tf_static"][0][1], TFMessage)
    assert {t.child_frame_id for t in static.transforms} == {
        "base_link", *(c for c, (_, kind) in _urdf_joints().items() if kind == "fixed")}


def test_shipped_layout_shows_served_topics_and_fields(run):
    """Every topic and field the Foxglove layout names is one the view serves."""
    import json
    import re
    from pathlib import Path

    from twokpi.nodes.bag_ros import message_class

    *_, watcher = run
    channels = watcher.good.received.channels
    layout = json.loads((Path(__file__).resolve().parents[2] / "ros2_ws/src/twokpi_bringup"
                         / "foxglove/twokpi-layout.json").read_text())
    paths = [p["value"] for config in layout["configById"].values()
             for p in config.get("paths", [])]
    assert len(paths) >= 8
    for path in paths:
        topic, *fields = path.split(".")
        value = message_class(channels[topic]["schemaName"])()
        for field in fields:
            name = re.sub(r"\[\d+\]$", "", field)
            assert hasattr(value, name), path
            value = getattr(value, name)
    urdf = layout["configById"]["3D!twokpi"]["layers"]["urdf"]
    assert urdf["topic"] in channels


def test_replay_with_view_serves_the_bag(run):
    """twokpi-replay --view: the bag's messages reach a Foxglove client; Ctrl-C ends both."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from mcap_ros2.reader import read_ros2_messages
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    _, _, bag, *_ = run
    recorded = {tuple(m.ros_msg.position) for m in read_ros2_messages(
        str(next(bag.glob("*.mcap"))), topics=["/joint_states"])}
    port = _free_port()
    replay = subprocess.Popen(
        [str(Path(sys.executable).parent / "twokpi-replay"), str(bag), "--view", str(port),
         "--loop", "--rate", "4", "--topics", "/joint_states", "/robot_description"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        with FoxClient(f"ws://127.0.0.1:{port}") as client:
            assert client.pump(lambda r: {"/joint_states", "/robot_description"}
                               <= set(r.channels))
            client.subscribe("/joint_states", "/robot_description")
            assert client.pump(lambda r: len(r.messages.get("/joint_states", [])) >= 50
                               and r.messages.get("/robot_description"))
            served = [deserialize_message(d, JointState)
                      for _, d in client.received.messages["/joint_states"]]
            assert client.received.times  # the replayed /clock as the server's time
    finally:
        replay.send_signal(signal.SIGINT)
        out, _ = replay.communicate(timeout=30)
    assert {tuple(s.position) for s in served} <= recorded
    assert replay.returncode == 0, out
