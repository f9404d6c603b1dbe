"""The Fast DDS profile twokpi-graph and twokpi-demo start with (twokpi_bringup/dds.py)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from twokpi_bringup.dds import PROFILES_ENV, use_graph_profile

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_profile_shortens_announcements_and_the_discovery_writers_heartbeat_only():
    env: dict[str, str] = {}
    path = use_graph_profile(env)
    assert env == {PROFILES_ENV[0]: path} and use_graph_profile(dict(env)) is None
    assert use_graph_profile({}) == path  # one file for every graph
    root = ET.parse(path).getroot()
    lease = root.find(".//p:participant[@is_default_profile='true']//p:leaseAnnouncement", NS)
    assert lease.find("p:nanosec", NS).text == "200000000"
    writers = root.findall(".//p:data_writer", NS)
    # no default writer profile: the graph's own topics keep Fast DDS's defaults
    assert [w.get("profile_name") for w in writers] == ["ros_discovery_info"]
    assert writers[0].get("is_default_profile") is None
    # nothing about where discovery goes (the range stays the environment's)
    assert root.find(".//p:initialPeersList", NS) is None
    assert root.find(".//p:transport_descriptors", NS) is None


def test_a_profiles_file_the_user_set_is_left_alone():
    for name in PROFILES_ENV:
        env = {name: "/etc/mine.xml"}
        assert use_graph_profile(env) is None and env == {name: "/etc/mine.xml"}
