"""The recorder node against real publishers over DDS (loopback, a domain of its own)."""

from __future__ import annotations

import re
import signal

import pytest
from clirun import start_cli, wait_for_line
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from twokpi.bag.reader import count_messages, iter_messages, read_topics
from twokpi.nodes.recorder import Recorder

# A domain of each test's own: these tests count the subscribers of the topics they
# publish, which an endpoint on the run's domain from an earlier test would add to.
pytestmark = [pytest.mark.ros, pytest.mark.usefixtures("own_domain")]

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
URDF = "<robot name='twokpi'/>"


def _joint_state(i: int) -> JointState:
    msg = JointState()
    msg.name = ["theta1"]
    msg.position = [float(i)]
    return msg


def _publish_in_batches(executor, recorder, pub, topic: str, n: int, batch: int = 25):
    """Publish n messages, letting the recorder drain each batch (no queue overflow)."""
    for start in range(0, n, batch):
        for i in range(start, min(start + batch, n)):
            pub.publish(_joint_state(i))
        done = min(start + batch, n)
        assert executor.spin_until(lambda: recorder.counts.get(topic, 0) >= done)


def test_records_every_published_message(executor, tmp_path):
    ex = executor
    talker = ex.add(Node("talker", context=ex.context))
    description = talker.create_publisher(String, "/robot_description", LATCHED)
    description.publish(String(data=URDF))  # before the recorder exists: latched
    joints = talker.create_publisher(JointState, "/joint_states", 100)
    recorder = ex.add(Recorder(name="run", output_root=str(tmp_path), context=ex.context,
                               topics=["/joint_states", "robot_description", "/later"],
                               discovery_period=0.05))
    assert ex.spin_until(lambda: joints.get_subscription_count() == 1
                         and recorder.counts.get("/robot_description") == 1), (
        joints.get_subscription_count(),
        [f"{i.node_namespace}{i.node_name}" for i in
         talker.get_subscriptions_info_by_topic("/joint_states")],
        recorder.counts)

    _publish_in_batches(ex, recorder, joints, "/joint_states", 300)
    later = talker.create_publisher(JointState, "/later", 10)  # found by re-discovery
    assert ex.spin_until(lambda: later.get_subscription_count() == 1)
    _publish_in_batches(ex, recorder, later, "/later", 10)
    counts = recorder.close()

    published = {"/joint_states": 300, "/robot_description": 1, "/later": 10}
    assert counts == published
    assert count_messages(tmp_path / "run") == published
    topics = read_topics(tmp_path / "run")
    assert topics["/robot_description"].offered_qos_profiles[0].durability == "transient_local"
    assert topics["/joint_states"].type == "sensor_msgs/msg/JointState"
    with AnyReader([tmp_path / "run"]) as reader:
        positions = [reader.deserialize(raw, c.msgtype).position[0]
                     for c, _, raw in reader.messages() if c.topic == "/joint_states"]
    assert positions == [float(i) for i in range(300)]
    for msg in iter_messages(tmp_path / "run", ["/joint_states"]):
        assert msg.publish_time <= msg.log_time  # send time, then receive time (wall)


def test_records_everything_in_sim_time(executor, tmp_path):
    ex = executor
    talker = ex.add(Node("talker", context=ex.context))
    clock = talker.create_publisher(Clock, "/clock", 10)
    joints = talker.create_publisher(JointState, "/joint_states", 100)
    recorder = ex.add(Recorder(
        name="sim", output_root=str(tmp_path), context=ex.context, discovery_period=0.05,
        exclude=r"^/(rosout|parameter_events)$",
        parameter_overrides=[Parameter("use_sim_time", value=True)]))
    assert ex.spin_until(lambda: {"/clock", "/joint_states"} <= set(recorder.recorded_topics))
    sim = Clock()
    sim.clock.sec = 42
    clock.publish(sim)
    assert ex.spin_until(lambda: recorder.get_clock().now().nanoseconds == 42 * 10**9)
    _publish_in_batches(ex, recorder, joints, "/joint_states", 5)
    counts = recorder.close()

    assert set(counts) == {"/clock", "/joint_states"}
    log_times = {m.log_time for m in iter_messages(tmp_path / "sim", ["/joint_states"])}
    assert log_times == {42 * 10**9}  # the receive time on the node's (sim) clock


def _record_one_latched_message(executor, *args):
    """twokpi-record `args` while /robot_description (and /other) hold a message each;
    stopped by SIGTERM once its progress line (messages and MB so far) counts one."""
    talker = executor.add(Node("talker", context=executor.context))
    talker.create_publisher(String, "/robot_description", LATCHED).publish(String(data=URDF))
    other = talker.create_publisher(String, "/other", LATCHED)
    other.publish(String(data="x" * 300_000))
    child = start_cli("record", *args, "--ros-args", "-p", "progress_period:=0.1")
    try:
        wait_for_line(child.stderr, r"\b1 messages, 0\.0 MB on 1 topics", timeout=30)
        child.send_signal(signal.SIGTERM)
        out, err = child.communicate(timeout=30)
    finally:
        child.kill()
    assert child.returncode == 0, err
    assert "Traceback" not in err
    return out


def test_cli_finishes_the_bag_on_sigterm(executor, tmp_path):
    out = _record_one_latched_message(executor, "/robot_description", "--name", "cli",
                                      "--root", str(tmp_path))
    assert re.search(r"/robot_description\s+1\n", out)
    assert count_messages(tmp_path / "cli") == {"/robot_description": 1}


def test_cli_output_and_topics_as_ros2_bag_record(executor, tmp_path):
    bag = tmp_path / "sub" / "mybag"
    out = _record_one_latched_message(executor, "-o", str(bag), "--topics", "/robot_description")
    assert f"wrote {bag}" in out
    assert count_messages(bag) == {"/robot_description": 1}  # not /other: not asked for
    assert set(read_topics(bag)) == {"/robot_description"}


@pytest.mark.parametrize("args, message", [
    (["-o", "x", "--name", "y"], "not both"),
    (["-o", "x", "--root", "y"], "not both"),
    (["-o", "."], "name a bag folder"),
])
def test_cli_refuses_a_bad_output_in_one_line(args, message):
    child = start_cli("record", *args)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 2
    assert err.count("\n") == 1 and message in err, err
