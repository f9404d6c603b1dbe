"""Test-wide set-up: DDS on loopback with the graph's discovery profile, a ROS domain of
this run's own.

The environment is fixed here, at import, before any test module imports rclpy, and
child processes started by tests inherit it. The rclpy fixtures (ros_context,
executor) and the graph's (twokpi_graph, swing) are twokpi's pytest plugin's
(twokpi/testing.py), the same a user's tests get.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

sys.path.insert(0, str(Path(__file__).parent / "support"))

from twokpi.rosdomain import claim_domain  # noqa: E402
from twokpi_bringup.dds import use_graph_profile  # noqa: E402

# The discovery profile twokpi-graph and twokpi-demo start with, for this process and
# every child: the tests' graphs, probes and tools discover one another as users' do.
use_graph_profile()

# Claimed free, held for the whole run: a graph a test starts knows from the lock (and
# CLAIMED_ENV) that no other graph can be on it unless a test started one.
_DOMAIN_LOCK = claim_domain("twokpi test run")

import pytest  # noqa: E402


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"


@pytest.fixture
def ros_env() -> dict[str, str]:
    """The environment for a child ROS process of this test run."""
    return dict(os.environ)


@pytest.fixture
def own_domain(monkeypatch) -> int:
    """A free ROS domain of this test's own, made the environment's for the test: an
    rclpy context made after it (request it before `ros_context`) and the children
    started meanwhile are on it. No endpoint an earlier test left on the run's domain
    (a killed node's, until its lease ends) can stand in for one this test waits for."""
    from twokpi.rosdomain import CLAIMED_ENV, claim_domain_id

    lock = claim_domain_id("twokpi test (own domain)")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(lock.domain_id))
    monkeypatch.setenv(CLAIMED_ENV, str(lock.domain_id))
    yield lock.domain_id
    lock.handle.close()
