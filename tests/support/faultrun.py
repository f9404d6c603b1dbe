"""Driving a fault scenario on a running graph: spin, swing, call, read diagnostics."""

from __future__ import annotations

import time

from faultprobe import FaultProbe
from std_srvs.srv import Trigger
from twokpi.nodes.runner import make_executor
from twokpi.nodes.swing_client import SwingClient
from twokpi.testing import request_swing, retire


class Run:
    """Drives the scenario and keeps what the tests judge."""

    def __init__(self, context, graph=None):
        self.context, self.graph = context, graph
        # The nodes' own executor: the probe takes every stream of a graph that runs
        # faster than real time, and must not trail it by seconds.
        self.executor = make_executor(context)
        self.probe = FaultProbe(context)
        self.executor.add_node(self.probe)
        self.following: list[SwingClient] = []  # the swings' clients still on the executor

    def spin_until(self, condition, timeout=120.0, what=""):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)

    def swing(self, maneuver, **kw) -> SwingClient:
        """A new swing; the clients of those that are over stop listening first."""
        for client in [c for c in self.following if c.done]:
            retire(self.executor, client)
            self.following.remove(client)
        client = request_swing(self.executor, self.context, maneuver, **kw)
        self.following.append(client)
        return client

    def call(self, service: str) -> Trigger.Response:
        client = self.probe.triggers[service]
        self.spin_until(client.service_is_ready, what=service)
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, what=f"an answer from {service}")
        return future.result()

    def diagnostics(self, node: str) -> dict:
        self.spin_until(lambda: self.probe.latest(node), what=f"diagnostics of {node}")
        return self.probe.latest(node)
