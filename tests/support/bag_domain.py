"""An rclpy context on a ROS domain of the test's own in 100..200, for the bag tests.

The bag tests keep off the run-wide domain of conftest.py: each test draws its own id
(ROS_DOMAIN_ID set in the environment for the test's duration, and passed to rclpy),
with discovery on loopback.
"""

from __future__ import annotations

import random

import pytest
from rosfixtures import SpinningExecutor


@pytest.fixture
def own_domain(monkeypatch) -> int:
    """A ROS domain id in 100..200, set in the environment (for children too)."""
    domain = random.SystemRandom().randint(100, 200)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@pytest.fixture
def own_executor(own_domain):
    """A SpinningExecutor on a fresh context in the test's own domain."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=own_domain)
    executor = SpinningExecutor(context)
    yield executor
    executor.close()
    context.try_shutdown()
