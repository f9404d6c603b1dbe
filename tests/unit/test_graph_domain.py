"""A graph's claim on its domain: the graph lock, when the locks answer for the whole
domain and when discovery must (twokpi_bringup/domain.py, twokpi/rosdomain.py); a node
started by hand's claim on its name (twokpi/nodes/presence.py); and the start-up phases'
clock (twokpi_bringup/phases.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from twokpi.nodes import presence
from twokpi.nodes.presence import NameTaken, claim_node_name
from twokpi.rosdomain import (
    CLAIMED_ENV,
    GRAPH,
    claim_domain_id,
    claimed_for_us,
    graph_holder,
    held_domains,
    lock_domain_id,
    lock_graph,
    lock_node,
    node_holder,
)
from twokpi.rosenv import discovery_stays_here
from twokpi_bringup.domain import locks_answer, open_graph_domain
from twokpi_bringup.graph import Graph
from twokpi_bringup.phases import Phases, process_start


def test_a_graph_lock_is_one_graphs_and_names_it_to_other_processes():
    domain = int(os.environ["ROS_DOMAIN_ID"])  # the test run's (conftest)
    first = lock_graph(domain, f"{GRAPH} (first)")
    try:
        assert first is not None
        assert lock_graph(domain, f"{GRAPH} (second)") is None  # another open file
        code = (f"from twokpi.rosdomain import graph_holder, held_domains; "
                f"print(graph_holder({domain})); print({domain} in held_domains())")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=60, check=True).stdout.split("\n")
        assert out[0].endswith(f"{GRAPH} (first)") and out[1] == "True"
    finally:
        first.handle.close()
    assert graph_holder(domain) is None and domain not in held_domains()


def test_the_locks_answer_only_for_a_domain_claimed_free_and_discovery_kept_here(monkeypatch):
    monkeypatch.delenv(CLAIMED_ENV, raising=False)
    claimed = claim_domain_id("x")
    by_hand = None
    try:
        assert claimed.claimed and claimed_for_us(claimed.domain_id, claimed)
        assert locks_answer(claimed.domain_id, claimed)
        # Discovery beyond this machine: a graph there holds none of our locks.
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
        assert not locks_answer(claimed.domain_id, claimed)
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        monkeypatch.setenv("ROS_STATIC_PEERS", "192.168.10.2")
        assert not locks_answer(claimed.domain_id, claimed)
        assert locks_answer(claimed.domain_id, claimed, own_peers=True)  # --hosts' own
        monkeypatch.delenv("ROS_STATIC_PEERS")
        # Held by the process that started us (a test run): it said so in CLAIMED_ENV.
        assert not claimed_for_us(claimed.domain_id, None)
        monkeypatch.setenv(CLAIMED_ENV, str(claimed.domain_id))
        assert locks_answer(claimed.domain_id, None)
        # A domain set by hand and found free: a graph without the lock may be on it.
        by_hand = next(lock for d in range(101, 0, -1)
                       if (lock := lock_domain_id(d, "y")) is not None)
        assert not by_hand.claimed and not locks_answer(by_hand.domain_id, by_hand)
        assert not locks_answer(105, None)  # outside the lockable ids
    finally:
        claimed.handle.close()
        if by_hand:
            by_hand.handle.close()


def test_discovery_stays_here_on_loopback_without_static_peers():
    assert discovery_stays_here({})  # the default range, LOCALHOST (rosenv)
    assert discovery_stays_here({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"})
    assert not discovery_stays_here({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"})
    assert not discovery_stays_here({"ROS_STATIC_PEERS": "10.0.0.2"})


def test_a_node_name_is_one_processes_where_the_locks_answer_no_discovery_is_asked(
        monkeypatch):
    domain = claim_domain_id("x")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain.domain_id))
    monkeypatch.setenv(CLAIMED_ENV, str(domain.domain_id))
    asked = []
    monkeypatch.setattr(presence, "present", lambda *a: asked.append(a) or [])
    try:
        first = claim_node_name(None, "sim")  # no context: the locks alone answered
        assert asked == [] and node_holder(domain.domain_id, "sim").endswith("node sim")
        with pytest.raises(NameTaken, match=f"pid {os.getpid()} of this machine"):
            claim_node_name(None, "sim")  # another open file: another process's claim
        second = claim_node_name(None, "derivator")  # another name is free
        first.handle.close()
        claim_node_name(None, "sim").handle.close()  # free again once released
        second.handle.close()
        assert asked == [] and node_holder(domain.domain_id, "sim") is None
    finally:
        domain.handle.close()


@pytest.mark.parametrize("where", ["graph lock held", "set by hand", "beyond loopback"])
def test_where_the_locks_cannot_answer_discovery_decides_and_a_found_name_is_not_kept(
        monkeypatch, where):
    domain = claim_domain_id("x")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain.domain_id))
    monkeypatch.setenv(CLAIMED_ENV, str(domain.domain_id))
    graph = lock_graph(domain.domain_id, f"{GRAPH} (x)") if where == "graph lock held" else None
    if where == "set by hand":
        monkeypatch.delenv(CLAIMED_ENV)
    if where == "beyond loopback":
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    found = []
    monkeypatch.setattr(presence, "present", lambda context, names: found)
    try:
        claim_node_name(None, "sim").handle.close()  # discovery saw nothing
        found.append("node sim")
        with pytest.raises(NameTaken, match="discovery"):
            claim_node_name(None, "sim")
        assert node_holder(domain.domain_id, "sim") is None  # the lock was let go
    finally:
        domain.handle.close()
        if graph:
            graph.handle.close()


def test_a_graph_is_refused_where_a_node_of_its_own_runs_by_hand(capsys):
    domain = int(os.environ["ROS_DOMAIN_ID"])  # the test run's (conftest)
    node = lock_node(domain, "planner", "node planner")
    try:
        assert open_graph_domain("twokpi-graph", domain, None, Graph()) is None
    finally:
        node.handle.close()
    err = capsys.readouterr().err
    assert f"ROS_DOMAIN_ID={domain} already has a twokpi graph" in err
    assert f"node planner (pid {os.getpid()} holds its lock)" in err
    assert graph_holder(domain) is None  # its graph lock let go


def test_process_start_reads_the_starttime_after_a_name_with_spaces_and_parens():
    # pid (comm) state ppid pgrp session tty tpgid flags minflt cminflt majflt cmajflt
    # utime stime cutime cstime priority nice threads itrealvalue starttime ...
    stat = "42 (a b) c) S 1 42 42 0 -1 4194560 10 0 0 0 3 1 0 0 20 0 1 0 12345 999 0"
    assert process_start(stat, ticks=100) == 123.45
    assert 0 < process_start() <= time.clock_gettime(time.CLOCK_BOOTTIME)


def test_phases_say_the_time_since_the_origin_and_since_the_last_phase():
    now = iter([1.5, 4.0])
    lines = []
    phase = Phases(say=lines.append, clock=lambda: next(now), origin=1.0)
    phase("imports")
    phase("ready")
    assert lines == ["  0.50 s  (+ 0.50)  imports", "  3.00 s  (+ 2.50)  ready"]
    Phases(origin=0.0)("nothing said")  # without --verbose
