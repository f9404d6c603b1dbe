"""The Fast DDS profile twokpi-graph and twokpi-demo start with (twokpi_bringup/dds.py)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from twokpi_bringup.dds import PROFILES_ENV, profile_in_use, use_graph_profile

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_profile_shortens_announcements_and_heartbeats_and_receives_over_udp_only():
    env: dict[str, str] = {}
    path = use_graph_profile(env)
    assert env == {PROFILES_ENV[0]: path} and use_graph_profile(dict(env)) is None
    assert use_graph_profile({}) == path  # one file for every graph
    root = ET.parse(path).getroot()
    lease = root.find(".//p:participant[@is_default_profile='true']//p:leaseAnnouncement", NS)
    assert lease.find("p:nanosec", NS).text == "200000000"
    writers = {w.get("profile_name"): w for w in root.findall(".//p:data_writer", NS)}
    # the default writer (every topic of the graph) and the discovery info's, 0.1 s each,
    # and nothing else of theirs changed (no QoS, no resource limits)
    assert set(writers) == {"twokpi_writer", "ros_discovery_info"}
    assert writers["twokpi_writer"].get("is_default_profile") == "true"
    for writer in writers.values():
        assert [e.tag.split("}")[1] for e in writer.iter()] == [
            "data_writer", "times", "heartbeatPeriod", "sec", "nanosec"]
        period = writer.find(".//p:heartbeatPeriod", NS)
        assert (period.find("p:sec", NS).text, period.find("p:nanosec", NS).text) == (
            "0", "100000000")
    # user data is received on UDP only (no shared-memory port), on every interface the
    # UDP transport has, on a port of Fast DDS's choosing: one locator, no address, no port
    locators = root.find(".//p:participant//p:defaultUnicastLocatorList", NS)
    assert [e.tag.split("}")[1] for e in locators.iter()] == [
        "defaultUnicastLocatorList", "locator", "udpv4"]
    # nothing about where discovery goes (the range stays the environment's)
    assert root.find(".//p:initialPeersList", NS) is None
    assert root.find(".//p:metatrafficUnicastLocatorList", NS) is None
    assert root.find(".//p:transport_descriptors", NS) is None


def test_a_profiles_file_the_user_set_is_left_alone():
    for name in PROFILES_ENV:
        env = {name: "/etc/mine.xml"}
        assert use_graph_profile(env) is None and env == {name: "/etc/mine.xml"}


def test_the_profile_in_use_is_ours_or_the_users():
    assert profile_in_use({}) is None
    env: dict[str, str] = {}
    assert profile_in_use(env) is None and profile_in_use(env | {PROFILES_ENV[1]: ""}) is None
    path = use_graph_profile(env)
    assert profile_in_use(env) == path
    for name in PROFILES_ENV:
        assert profile_in_use({name: "/etc/mine.xml"}) == "/etc/mine.xml"
