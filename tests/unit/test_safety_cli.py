"""`twokpi-swing stop` and `twokpi-swing reset`: the emergency stop from a terminal; and a
service that does not answer."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from twokpi.nodes.joint_controller import JointControllerNode
from twokpi.nodes.params import overrides_from_yaml
from twokpi.nodes.qos import STREAM
from twokpi_bringup import params_file
from twokpi_interfaces.msg import PendulumState
from twokpi_interfaces.srv import PlanManeuver

pytestmark = pytest.mark.ros

SWING = Path(sys.executable).parent / "twokpi-swing"


def _cli(executor, env, *args):
    """Run twokpi-swing in a child process while this process serves its call."""
    proc = subprocess.Popen([str(SWING), *args, "--wait", "20"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert executor.spin_until(lambda: proc.poll() is not None, timeout=60)
    return proc.returncode, proc.stdout.read()


def test_stop_and_reset_from_the_command_line(executor, ros_env):
    jc = executor.add(JointControllerNode(
        context=executor.context,
        parameter_overrides=overrides_from_yaml(params_file(), "joint_controller")))
    code, out = _cli(executor, ros_env, "reset")
    assert code == 1 and "no emergency stop" in out
    code, out = _cli(executor, ros_env, "stop")
    assert code == 0 and "emergency stop" in out and jc.instants.emergency_stop
    code, out = _cli(executor, ros_env, "reset")
    assert code == 0 and "released" in out and not jc.instants.emergency_stop


class _Unanswered:
    """A real service (and the streams twokpi-swing follows) that answers only once
    released: its callback waits, on an executor thread of its own."""

    def __init__(self, srv_type, name: str):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = Node("unanswered", context=self.context)
        self.release = threading.Event()
        self.node.create_service(srv_type, name, self._late)
        for msg_type, topic in ((PendulumState, "/pendulum_state"), (JointState, "/joint_efforts")):
            self.node.create_publisher(msg_type, topic, STREAM)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)

    def _late(self, request, response):
        self.release.wait(timeout=120)
        return response

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.release.set()
        self.executor.shutdown()
        self.thread.join(timeout=30)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.mark.parametrize("args, service, srv_type", [
    (("reset",), "/reset", Trigger), (("swing_up",), "/plan", PlanManeuver)])
def test_an_answer_that_never_comes_is_said_within_the_wait(ros_env, args, service, srv_type):
    with _Unanswered(srv_type, service):
        proc = subprocess.run([str(SWING), *args, "--wait", "3"], env=ros_env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
    assert proc.returncode == 2, proc.stdout
    assert f"no answer from {service} within 3 s" in proc.stdout
    assert "Traceback" not in proc.stdout
