"""The live view's pure parts: channel specs, latched topics, demand, kept messages."""

import threading
from dataclasses import replace

import pytest
from twokpi.bag.errors import BagError
from twokpi.bag.msgdef import MessageDefinitions
from twokpi.bag.qos import QosProfile
from twokpi.view.channels import Demand, Latched, channel_spec, latched_depth

STREAM = QosProfile(depth=1000)
LATCHED = QosProfile(depth=1, durability="transient_local")


def test_latched_only_when_every_publisher_is_transient_local():
    assert latched_depth([LATCHED]) == 1
    assert latched_depth([replace(LATCHED, depth=10), LATCHED]) == 10
    assert latched_depth([LATCHED, STREAM]) == 0
    assert latched_depth([STREAM]) == 0
    assert latched_depth([]) == 0


def test_channel_spec_holds_the_full_definition_as_bags_do():
    definitions = MessageDefinitions()
    spec = channel_spec("/pendulum_state", "twokpi_interfaces/PendulumState", [STREAM],
                        definitions)
    assert spec.schema_name == "twokpi_interfaces/msg/PendulumState"
    assert spec.schema == definitions.full_text(spec.schema_name).encode()
    assert b"MSG: geometry_msgs/Vector3" in spec.schema and spec.latched_depth == 0
    described = channel_spec("/robot_description", "std_msgs/msg/String", [LATCHED],
                             definitions)
    assert described.latched_depth == 1


def test_channel_spec_of_an_unknown_type_is_a_bag_error():
    with pytest.raises(BagError):
        channel_spec("/x", "no_such_pkg/msg/Nothing", [STREAM], MessageDefinitions())


def test_demand_reports_each_subscription_and_unsubscription():
    demand = Demand()
    demand.subscribe("/a", 1)
    demand.subscribe("/a", 2)
    assert demand.watched("/a") and not demand.watched("/b")
    demand.unsubscribe("/a", 1)
    assert demand.watched("/a")
    demand.unsubscribe("/a", 2)
    demand.unsubscribe("/b", 7)  # never subscribed: a client's mistake, no harm
    assert not demand.watched("/a")
    assert demand.changes() == [("/a", 1, True), ("/a", 2, True), ("/a", 1, False),
                                ("/a", 2, False), ("/b", 7, False)]
    assert demand.changes() == []


def test_demand_is_safe_from_the_server_threads():
    demand = Demand()

    def client(i):
        for _ in range(200):
            demand.subscribe("/t", i)
            demand.unsubscribe("/t", i)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    changes = demand.changes()
    assert sum(1 for _, _, on in changes if on) == 800
    assert not demand.watched("/t")


def test_latched_keeps_the_last_depth_messages_of_latched_topics_only():
    latched = Latched()
    latched.add_topic("/mode", 2)
    for i in range(3):
        assert latched.keep("/mode", i, bytes([i]))
        assert not latched.keep("/stream", i, bytes([i]))
    assert latched.kept("/mode") == [(1, b"\x01"), (2, b"\x02")]
    assert latched.kept("/stream") == []
    assert latched.is_latched("/mode") and not latched.is_latched("/stream")
