"""The hosts themselves (twokpi_bringup/hosts.py): what they hold, the link's faults,
and that they are always removed: after an exception, on SIGINT and SIGTERM of
`twokpi-hosts`, and, after a SIGKILL, by the next run. No ROS here: plain UDP."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from capabilities import netns_refused
from splitgraph import BIN, root_links, root_routes
from twokpi_bringup import hosts as netns

pytestmark = pytest.mark.skipif(bool(netns_refused()), reason=netns_refused())

PORT = 40213
#: Receives datagrams on the control host's address and prints each, one per line.
RECEIVER = ("import socket, sys\n"
            "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
            f"s.bind(('{netns.ADDRESSES[netns.CONTROL]}', {PORT}))\n"
            "print('bound', flush=True)\n"
            "while True:\n"
            "    print(s.recv(100).decode(), flush=True)\n")


def _send(hosts: netns.Hosts, text: str) -> subprocess.CompletedProcess:
    """One datagram from the robot host to the control host's receiver."""
    code = ("import socket\n"
            f"socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto({text!r}.encode(), "
            f"('{netns.ADDRESSES[netns.CONTROL]}', {PORT}))\n")
    return subprocess.run(hosts.prefix(netns.ROBOT) + [sys.executable, "-c", code],
                          capture_output=True, text=True)


def test_two_hosts_with_only_their_link_and_nothing_in_the_root_namespace():
    before = root_links(), root_routes()
    with netns.Hosts() as hosts:
        during = root_links(), root_routes()
        for host in netns.HOSTS:
            out = subprocess.run(["ip", "-n", hosts.netns(host), "-o", "-4", "addr"],
                                 capture_output=True, text=True, check=True).stdout
            addresses = sorted(line.split()[1] + " " + line.split()[3] for line in out.splitlines())
            assert addresses == sorted(["lo 127.0.0.1/8",
                                        f"{hosts.veth(host)} {netns.ADDRESSES[host]}/30"])
            assert hosts.link_state(host) == "UP"
    assert during == before and (root_links(), root_routes()) == before
    assert not hosts.exists()


def test_the_hosts_are_removed_after_an_exception():
    with pytest.raises(RuntimeError, match="boom"):
        with netns.Hosts() as hosts:
            assert hosts.exists()
            raise RuntimeError("boom")
    assert not hosts.exists()


def test_the_link_taken_down_cuts_the_hosts_apart_and_brought_up_joins_them_again():
    with netns.Hosts() as hosts:
        receiver = subprocess.Popen(hosts.prefix(netns.CONTROL) + [sys.executable, "-c",
                                                                    RECEIVER],
                                    stdout=subprocess.PIPE, text=True)
        try:
            assert receiver.stdout.readline().strip() == "bound"
            assert _send(hosts, "one").returncode == 0
            assert receiver.stdout.readline().strip() == "one"
            hosts.set_link(False)
            assert {hosts.link_state(h) for h in netns.HOSTS} == {"DOWN"}  # no carrier
            unplugged = _send(hosts, "lost")
            assert unplugged.returncode != 0 and "unreachable" in unplugged.stderr
            hosts.set_link(True)
            assert {hosts.link_state(h) for h in netns.HOSTS} == {"UP"}
            assert _send(hosts, "two").returncode == 0
            assert receiver.stdout.readline().strip() == "two"
            assert hosts.counters(netns.CONTROL)["rx_packets"] >= 2
        finally:
            receiver.kill()
            receiver.wait()


def _start_cli() -> tuple[subprocess.Popen, netns.Hosts]:
    proc = subprocess.Popen([str(BIN / "twokpi-hosts")], stdout=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    assert "run id" in first, first
    return proc, netns.Hosts(first.split("run id ")[1].split()[0])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_twokpi_hosts_removes_them_on_a_signal(sig):
    proc, hosts = _start_cli()
    assert hosts.exists()
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == 0
    assert not hosts.exists()


def test_hosts_left_by_a_killed_run_are_removed_by_the_next():
    proc, hosts = _start_cli()
    proc.kill()
    proc.wait()
    assert hosts.exists()  # SIGKILL leaves no chance to clean up
    with netns.Hosts() as fresh:
        assert not hosts.exists() and fresh.exists()
