"""`twokpi-swing stop` and `twokpi-swing reset`: the emergency stop from a terminal; and a
service that does not answer."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.task import Future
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


def _cli(executor, env, *args, wait: float = 20):
    """Run twokpi-swing in a child process while this process serves its call."""
    proc = subprocess.Popen([str(SWING), *args, "--wait", f"{wait:g}"],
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


def _unanswered(context, srv_type, name: str) -> Node:
    """A real service that never answers (its callback waits on a future nobody
    completes, so the executor goes on), and the streams twokpi-swing follows."""
    node = Node("unanswered", context=context)

    async def never(request, response):
        await Future()

    node.create_service(srv_type, name, never)
    for msg_type, topic in ((PendulumState, "/pendulum_state"), (JointState, "/joint_efforts")):
        node.create_publisher(msg_type, topic, STREAM)
    return node


@pytest.mark.parametrize("args, service, srv_type", [
    (("reset",), "/reset", Trigger), (("swing_up",), "/plan", PlanManeuver)])
def test_an_answer_that_never_comes_is_said_within_the_wait(executor, ros_env, args, service,
                                                            srv_type):
    executor.add(_unanswered(executor.context, srv_type, service))
    code, out = _cli(executor, ros_env, *args, wait=3)
    assert code == 2, out
    assert f"no answer from {service} within 3 s" in out
    assert "Traceback" not in out
