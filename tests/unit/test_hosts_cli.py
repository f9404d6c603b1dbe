"""The hosts' names, DDS environment and placement, and the refusal without root."""

from __future__ import annotations

import pytest
from twokpi_bringup import graph
from twokpi_bringup import hosts as netns


def test_names_fit_the_kernel_limits_and_differ_between_runs():
    a, b = netns.Hosts(), netns.Hosts()
    assert a.run_id != b.run_id
    longest = netns.Hosts(f"{4194304}x{'f' * 4}")  # the largest pid Linux allows
    for host in netns.HOSTS:
        assert len(longest.veth(host)) <= 15  # IFNAMSIZ - 1
    assert {a.netns(h) for h in netns.HOSTS}.isdisjoint(b.netns(h) for h in netns.HOSTS)


def test_each_host_discovers_on_its_loopback_and_the_other_host_by_unicast():
    hosts = netns.Hosts()
    robot = hosts.env(netns.ROBOT,
                      {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    control = hosts.env(netns.CONTROL, {})
    assert robot == {"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                     "ROS_STATIC_PEERS": netns.ADDRESSES[netns.CONTROL]}
    assert control["ROS_STATIC_PEERS"] == netns.ADDRESSES[netns.ROBOT]


def test_every_node_of_the_graph_has_a_host_the_simulator_and_derivator_on_the_robot():
    names = {name for _, name in graph.NODES + (graph.RECORDER, graph.VIEW)}
    assert set(netns.PLACEMENT) == names
    assert {n for n, h in netns.PLACEMENT.items() if h == netns.ROBOT} == {"sim", "derivator"}


#: /proc/self/status of a process without CAP_NET_ADMIN (bit 12), CAP_SYS_ADMIN kept.
NO_NET_ADMIN = f"Name:\tx\nCapEff:\t{(1 << 21) | (1 << 7):016x}\n"


def test_the_capabilities_are_read_from_the_effective_mask():
    caps = netns.effective_capabilities(NO_NET_ADMIN)
    assert caps >> 21 & 1 and not caps >> 12 & 1


@pytest.mark.parametrize("command", [["up"], ["exec", "control", "--", "true"], ["clean"]])
def test_twokpi_hosts_refuses_without_the_capability_in_one_line(monkeypatch, capsys, command):
    monkeypatch.setattr(netns, "effective_capabilities", lambda: 1 << 21)
    monkeypatch.setattr(netns.shutil, "which", lambda _: "/usr/sbin/ip")
    assert netns.main(command) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "need CAP_NET_ADMIN" in err and "sudo" in err


def test_twokpi_graph_hosts_refuses_without_ip_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(netns.shutil, "which", lambda _: None)
    assert graph.main(["--hosts"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "`ip` command (iproute2) is missing" in err


def test_a_process_group_runs_on_one_host():
    hosts = netns.Hosts()
    assert graph.Graph(hosts=hosts, groups=(("sim", "derivator"),)).processes()
    with pytest.raises(ValueError, match="spans two hosts"):
        graph.Graph(hosts=hosts, groups=(("sim", "joint_controller"),)).processes()
