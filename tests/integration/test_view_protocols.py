"""The live view lets in clients of either name of the Foxglove protocol, and no other.

A talker publishes a JointState on a domain of the test's own; twokpi's View node, in
this process, serves it through its relay (twokpi/view/relay.py). A client offering
only `foxglove.websocket.v1` (the published specification's name) and one offering
only `foxglove.sdk.v1` (foxglove-sdk's) both get the channels and decodable messages;
one offering neither is refused with HTTP 400 naming both.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from foxclient import FoxClient
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from twokpi.nodes.convert import joint_state
from twokpi.nodes.qos import STREAM
from twokpi.view.relay import SUBPROTOCOLS

pytestmark = pytest.mark.ros


@pytest.fixture
def view(ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from twokpi.nodes.view import View

    talker = Node("talker", context=ros_context)
    pub = talker.create_publisher(JointState, "/joint_states", STREAM)
    view = View(port=0, context=ros_context, discovery_period=0.05)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(talker)
    executor.add_node(view)
    stop = threading.Event()
    sent = [0]

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.01)
            if pub.get_subscription_count():
                sent[0] += 1
                pub.publish(joint_state(["a", "b"], sent[0], position=np.array([1.0, 2.0])))

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    yield view
    stop.set()
    spinner.join(timeout=10)
    view.close()
    view.destroy_node()
    talker.destroy_node()


@pytest.mark.parametrize("subprotocol", SUBPROTOCOLS)
def test_a_client_of_either_name_gets_channels_and_messages(view, subprotocol):
    with FoxClient(view.url, subprotocol=subprotocol) as client:
        assert client.ws.subprotocol == subprotocol
        assert client.pump(lambda r: "/joint_states" in r.channels)
        client.subscribe("/joint_states")
        assert client.pump(lambda r: len(r.messages.get("/joint_states", [])) >= 3)
    msg = deserialize_message(client.received.messages["/joint_states"][-1][1], JointState)
    assert list(msg.name) == ["a", "b"] and list(msg.position) == [1.0, 2.0]


def test_a_client_of_another_protocol_is_refused(view):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    with pytest.raises(InvalidStatus) as refused:
        connect(view.url, subprotocols=["ros.bridge.v2"], proxy=None, open_timeout=5)
    response = refused.value.response
    assert response.status_code == 400
    assert all(name.encode() in response.body for name in SUBPROTOCOLS)
