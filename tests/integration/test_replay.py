"""The replay node plays a bag to real subscribers: same messages, same order, /clock."""

from __future__ import annotations

import threading
import time

import pytest
from clirun import start_cli
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from twokpi.bag.mcap_writer import BagWriter
from twokpi.bag.qos import QosProfile
from twokpi.nodes.replay import Replay

pytestmark = pytest.mark.ros

T0 = 5 * 10**9
PERIOD = 4_000_000  # 4 ms between recorded joint states
N = 100
RATE = 4.0
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _clock(ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
    return msg


def _write_bag(path, with_clock: bool):
    with BagWriter(path, serialize=serialize_message) as writer:
        # Offered deep, as the graph's streams are: a listener held up by CPU load then
        # catches up instead of losing messages (the replay offers the recorded depth).
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState",
                         [QosProfile(depth=4 * N)])
        writer.add_topic("/robot_description", "std_msgs/msg/String",
                         [QosProfile(depth=1, durability="transient_local")])
        if with_clock:
            writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [QosProfile(depth=4 * N)])
        writer.write_message("/robot_description", String(data="<robot/>"), T0)
        for i in range(N):
            msg = JointState()
            msg.position = [float(i)]
            if with_clock:
                writer.write_message("/clock", _clock(T0 + i * PERIOD), T0 + i * PERIOD)
            writer.write_message("/joint_states", msg, T0 + i * PERIOD + 1)
    return path


class Listener:
    """Collects what the replay publishes."""

    def __init__(self, executor):
        self.node = executor.add(Node("listener", context=executor.context))
        self.positions: list[float] = []
        self.clocks: list[int] = []
        self.descriptions: list[str] = []
        self.node.create_subscription(JointState, "/joint_states",
                                      lambda m: self.positions.append(m.position[0]), 4 * N)
        self.node.create_subscription(
            Clock, "/clock",
            lambda m: self.clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 4 * N)

    def late_join_description(self):
        self.node.create_subscription(String, "/robot_description",
                                      lambda m: self.descriptions.append(m.data), LATCHED)


def test_replays_messages_in_order_with_a_generated_clock(executor, tmp_path):
    bag = _write_bag(tmp_path / "bag", with_clock=False)
    listener = Listener(executor)
    replay = executor.add(Replay(bag, rate=RATE, context=executor.context))
    assert executor.spin_until(lambda: replay.all_matched(["/joint_states", "/clock"]))
    player = threading.Thread(target=replay.play)
    started = time.monotonic()
    player.start()
    assert executor.spin_until(lambda: len(listener.positions) == N)
    player.join(timeout=10)
    elapsed = time.monotonic() - started

    assert listener.positions == [float(i) for i in range(N)]
    assert replay.published == N + 1
    assert elapsed >= (N - 1) * PERIOD * 1e-9 / RATE * 0.95  # paced, not flooded
    assert executor.spin_until(lambda: len(listener.clocks) == N)
    assert listener.clocks == [T0 + i * PERIOD for i in range(N)]  # a tick per 4 ms
    listener.late_join_description()  # replayed transient-local: a late joiner gets it
    assert executor.spin_until(lambda: listener.descriptions == ["<robot/>"])


def test_a_recorded_clock_is_replayed_alone(executor, tmp_path):
    bag = _write_bag(tmp_path / "bag", with_clock=True)
    listener = Listener(executor)
    replay = executor.add(Replay(bag, rate=RATE, topics=["/joint_states"],
                                     clock_period=0.001, context=executor.context))
    assert executor.spin_until(replay.all_matched)
    replay.play()
    assert executor.spin_until(lambda: len(listener.positions) == N
                                   and len(listener.clocks) == N)
    assert listener.node.count_publishers("/clock") == 1
    # The recorded ticks exactly: a generated 1 ms clock would have added more.
    assert listener.clocks == [T0 + i * PERIOD for i in range(N)]


def test_no_clock(executor, tmp_path):
    bag = _write_bag(tmp_path / "bag", with_clock=True)
    replay = executor.add(Replay(bag, clock=False, context=executor.context))
    assert replay.topics == ["/joint_states", "/robot_description"]
    assert replay.count_publishers("/clock") == 0  # neither recorded nor generated


def test_start_offset_plays_from_there_with_the_latched_description(executor, tmp_path):
    bag = _write_bag(tmp_path / "bag", with_clock=False)
    listener = Listener(executor)
    listener.late_join_description()
    replay = executor.add(Replay(bag, rate=RATE, start_offset=0.2, context=executor.context))
    assert executor.spin_until(replay.all_matched)
    player = threading.Thread(target=replay.play)
    player.start()
    assert executor.spin_until(lambda: len(listener.positions) == N - 50)
    player.join(timeout=10)
    # 0.2 s into the bag: the joint states from the 50th on (4 ms apart), and the
    # description recorded at its start (latched), which a viewer needs.
    assert listener.positions == [float(i) for i in range(50, N)]
    assert executor.spin_until(lambda: listener.descriptions == ["<robot/>"])
    assert listener.clocks[0] == T0 + 50 * PERIOD


class StopAfter:
    """A progress display that stops the replay once it has published `n` messages."""

    def __init__(self, replay, n):
        self.replay, self.n = replay, n

    def update(self, wall, bag_time, published):
        if published >= self.n:
            self.replay.stop()


def test_loop_plays_each_message_again(executor, tmp_path):
    bag = _write_bag(tmp_path / "bag", with_clock=True)
    listener = Listener(executor)
    replay = executor.add(Replay(bag, rate=RATE, loop=True, topics=["/joint_states"],
                                 context=executor.context))
    assert executor.spin_until(replay.all_matched)
    # Two passes exactly (each N joint states and N recorded clocks), whatever the speed
    # of the listener: it gets them all from the queues (deeper than two passes).
    player = threading.Thread(target=replay.play, args=(StopAfter(replay, 4 * N),))
    player.start()
    assert executor.spin_until(lambda: len(listener.positions) == 2 * N
                                   and len(listener.clocks) == 2 * N)
    player.join(timeout=10)
    assert replay.published == 4 * N
    assert listener.positions == [float(i) for i in range(N)] * 2
    # Each pass restarts the bag's time: the recorded clock goes back to the start.
    assert listener.clocks == [T0 + i * PERIOD for i in range(N)] * 2


def test_cli_takes_ros2_bag_play_flags(own_domain, executor, tmp_path):
    # On a domain of its own: the replay starts once /joint_states and /clock have a
    # subscriber, and one an earlier test left on the run's domain (a killed node's, until
    # its lease ends) would let it start before the listener is matched.
    assert executor.context.get_domain_id() == own_domain
    bag = _write_bag(tmp_path / "bag", with_clock=False)
    listener = Listener(executor)
    child = start_cli("replay", str(bag), "-r", "4", "--topics", "/joint_states", "--start-offset",
                        "0.2", "-d", "0.1", "--clock", "500", "--wait", "20")
    try:
        # The last messages too: the replay waits for their acknowledgement before it
        # exits (without, 4 runs in 110 lost 1 to 3 of them).
        assert executor.spin_until(lambda: len(listener.positions) == N - 50, timeout=30), \
            f"{len(listener.positions)} of {N - 50} messages came: {listener.positions}"
        out, err = child.communicate(timeout=30)
    finally:
        child.kill()
    assert child.returncode == 0, err
    assert listener.positions == [float(i) for i in range(50, N)]
    # --clock 500: a tick every 2 ms of bag time, from the first message played on.
    first = T0 + 50 * PERIOD + 1
    assert executor.spin_until(lambda: listener.clocks[-1:] == [T0 + (N - 1) * PERIOD + 1])
    assert listener.clocks == [first + k * 2_000_000 for k in range(len(listener.clocks))]


@pytest.mark.parametrize("args, message", [
    (["-r", "0"], "rate must be positive"),
    (["--clock", "0"], "--clock must be positive"),
    (["--clock", "100", "--clock-period", "0.01"], "not both"),
    (["--no-clock", "--clock"], "cannot be combined"),
    (["--start-offset", "5"], "past the bag's end"),
    (["-d", "-1"], "must not be negative"),
])
def test_cli_refuses_bad_flags_in_one_line(tmp_path, args, message):
    bag = _write_bag(tmp_path / "bag", with_clock=False)
    child = start_cli("replay", str(bag), *args)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 2
    assert err.count("\n") == 1 and message in err, err
