"""twokpi's pytest plugin (entry point pytest11 `twokpi`): the node graph in a test, and
the judged outcome of a manoeuvre on it (docs/extending.md).

Installed with twokpi, so active in every pytest run of its venv. Fixtures:
- `twokpi_graph(overrides=None, processes=False)`: starts the whole graph for the test,
  in this process (every node on one executor, lockstep: deterministic) or as processes
  (`twokpi-graph --mode lockstep`, as a user starts it), with parameter `overrides`
  {node: {parameter: value}} over the graph's YAML, on a free ROS domain of its own
  (rosdomain.claim_domain_id), discovery on loopback; stopped after the test.
- `swing(maneuver, overrides=None, processes=False, **request)`: that manoeuvre
  through /plan on a graph of those overrides (one graph per overrides in a test),
  followed to its end: the summary of the one judge (analysis/outcome.py, through
  nodes/swing_client.SwingClient), "success" among it.
- `ros_context`, `executor`: an rclpy context on the environment's domain, and an
  executor the test spins until a condition holds (for tests of single nodes).
rclpy is imported when a fixture is used, not when pytest loads the plugin.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from twokpi.rosdomain import CLAIMED_ENV, claim_domain_id
from twokpi.rosenv import apply_ros_defaults

#: Wall seconds a graph may take to be ready (3 to 4 s on an idle 2-core machine).
READY_TIMEOUT = 120.0
#: Wall seconds for /plan and the followed streams, then for the answer to a request.
ANSWER_TIMEOUT = 60.0
#: Wall seconds a manoeuvre may take to its judged end (a lockstep up_hold_down: ~15 s).
SWING_TIMEOUT = 300.0
#: Wall seconds a process graph has to stop after its SIGINT before it is killed.
STOP_TIMEOUT = 30.0
#: What `twokpi-graph` prints once every node and link is up.
READY_LINE = r"^twokpi-graph: ready"


def pytest_configure(config) -> None:
    apply_ros_defaults()  # DDS discovery on loopback unless the user chose a range


# -- single nodes ------------------------------------------------------------------------
@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    yield context
    context.try_shutdown()


class SpinningExecutor:
    """A SingleThreadedExecutor that the test spins until a condition holds."""

    def __init__(self, context):
        from rclpy.executors import SingleThreadedExecutor

        self.context = context
        self._executor = SingleThreadedExecutor(context=context)
        self._nodes = []

    def add(self, node):
        self._executor.add_node(node)
        self._nodes.append(node)
        return node

    def spin_until(self, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until `condition()` is true; False if `timeout` (wall s) passes first."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            self._executor.spin_once(timeout_sec=0.05)
        return True

    def close(self):
        for node in self._nodes:
            self._executor.remove_node(node)
            node.destroy_node()
        self._executor.shutdown()


@pytest.fixture
def executor(ros_context):
    ex = SpinningExecutor(ros_context)
    yield ex
    ex.close()


# -- swings ------------------------------------------------------------------------------
def spin_until(executor, condition: Callable[[], bool], timeout: float, what: str) -> None:
    """Spin `executor` until `condition()`; TimeoutError naming `what` after `timeout`."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out ({timeout:g} s) waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


def request_swing(executor, context, maneuver: str, settle_time: float = 1.0,
                  **request):
    """A SwingClient on `executor`, once /plan and the followed streams are there, that
    has requested `maneuver` (PlanManeuver fields in `request`) and had its answer."""
    from twokpi.nodes.swing_client import SwingClient

    client = SwingClient(context=context, settle_time=settle_time)
    executor.add_node(client)
    spin_until(executor, client.client.service_is_ready, ANSWER_TIMEOUT, "/plan")
    if not client.wait_listening(executor.spin_once, ANSWER_TIMEOUT):
        raise TimeoutError("no /pendulum_state or /joint_efforts publisher")
    client.request(maneuver, **request)
    spin_until(executor, lambda: client.response is not None, ANSWER_TIMEOUT,
               f"an answer to {maneuver}")
    return client


def retire(executor, client) -> None:
    """Take a finished SwingClient off `executor`; what it recorded stays readable.

    A client follows four streams (/clock every simulated millisecond among them) in
    Python callbacks: finished clients left on a test's executor multiplied that work, and
    under load its queue fell so far behind a lockstep graph that the answer to the next
    request was taken 85 to 95 s after it was sent (docs/faults.md, "Answers taken late").
    The node is not destroyed: the events executor may still run a callback it had queued
    for it, which must find its subscriptions alive; it goes with its context.
    """
    executor.remove_node(client)


def swing_on(graph, maneuver: str, settle_time: float = 1.0, **request) -> dict:
    """`maneuver` on a started graph, followed to its end: the judged summary."""
    client = request_swing(graph.executor, graph.context, maneuver, settle_time, **request)
    try:
        spin_until(graph.executor, lambda: client.done, SWING_TIMEOUT,
                   f"the end of {maneuver}")
        return client.summary()
    finally:
        retire(graph.executor, client)


# -- graphs ------------------------------------------------------------------------------
def _context(domain_id: int):
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    return context


class InProcessGraph:
    """Every node on one executor in this process (nodes/inprocess.py), lockstep."""

    def __init__(self, overrides: dict):
        from twokpi.nodes.inprocess import build_graph

        self.domain = claim_domain_id("twokpi pytest graph (in process)")
        self.context = _context(self.domain.domain_id)
        try:
            self.graph = build_graph(self.context, overrides=overrides)
        except BaseException:
            self.context.try_shutdown()
            self.domain.handle.close()
            raise
        self.nodes, self.executor = self.graph.nodes, self.graph.executor

    def swing(self, maneuver: str, **kwargs) -> dict:
        return swing_on(self, maneuver, **kwargs)

    def close(self) -> None:
        self.graph.close()
        self.context.try_shutdown()
        self.domain.handle.close()


class GraphScript:
    """A `twokpi-graph` process (the user's command) and its output lines, its nodes'
    too, also written to `log` as they come."""

    def __init__(self, log: Path, *args: str, env: dict | None = None):
        self.log = log
        self.lines: queue.Queue = queue.Queue()
        self.output: list[str] = []
        self.proc = subprocess.Popen([_script("twokpi-graph"), *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     env=dict(env or os.environ, PYTHONUNBUFFERED="1"))
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        with open(self.log, "w") as out:
            for line in self.proc.stdout:
                out.write(line)
                out.flush()
                self.output.append(line)
                self.lines.put(line)
        self.lines.put(None)  # the graph exited

    def wait_for(self, pattern: str, timeout: float) -> re.Match:
        """The first line from now on that matches `pattern`; TimeoutError naming the
        log if none comes within `timeout` wall seconds, RuntimeError if the graph exits."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise TimeoutError(f"no line matching {pattern!r} within {timeout:g} s "
                                   f"(graph log: {self.log})") from None
            if line is None:
                raise RuntimeError(f"twokpi-graph exited with {self.proc.wait()} before a "
                                   f"line matching {pattern!r}: "
                                   f"{''.join(self.output).strip()[-2000:]}")
            if m := re.search(pattern, line):
                return m

    def stop(self, timeout: float = STOP_TIMEOUT) -> tuple[int, str]:
        """Ctrl-C (it stops its nodes in order), killed after `timeout` wall seconds:
        the exit code and the whole output."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()  # its nodes get SIGTERM when it dies (PR_SET_PDEATHSIG)
            code = self.proc.wait()
        self._reader.join(timeout=10.0)  # it ends with the pipe
        return code, "".join(self.output)


class ProcessGraph:
    """The graph as `twokpi-graph --mode lockstep` starts it: a process per node."""

    def __init__(self, overrides: dict, log: Path):
        from twokpi.nodes.runner import make_executor

        self.domain = claim_domain_id("twokpi pytest graph (processes)")
        domain = str(self.domain.domain_id)
        # CLAIMED_ENV: the graph knows its domain was claimed free, and held for it.
        env = {**os.environ, "ROS_DOMAIN_ID": domain, CLAIMED_ENV: domain}
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        args = ["--mode", "lockstep"]
        for item in set_items(overrides):
            args += ["--set", item]
        self.script = GraphScript(log, *args, env=env)
        self.context = None
        try:
            self.script.wait_for(READY_LINE, READY_TIMEOUT)
            self.context = _context(self.domain.domain_id)
            self.executor = make_executor(self.context)
        except BaseException:
            self.close()
            raise

    def swing(self, maneuver: str, **kwargs) -> dict:
        return swing_on(self, maneuver, **kwargs)

    def close(self) -> None:
        if self.context is not None:
            self.executor.shutdown()
            self.context.try_shutdown()
        self.script.stop()
        self.domain.handle.close()


def set_items(overrides: dict) -> list[str]:
    """twokpi-graph --set items (NODE:PARAM:=VALUE) of {node: {parameter: value}}."""
    return [f"{node}:{name}:={_ros_value(value)}"
            for node, params in overrides.items() for name, value in params.items()]


def _ros_value(value) -> str:
    """A value as `--ros-args -p` reads it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_ros_value(v) for v in value) + "]"
    return str(value)


def _script(name: str) -> str:
    """The console script beside this interpreter (the venv's), else the one on PATH."""
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else (shutil.which(name) or name)


@pytest.fixture
def twokpi_graph(tmp_path):
    """Start a graph: `twokpi_graph(overrides=None, processes=False)`; each is stopped
    after the test."""
    started: list = []

    def start(overrides: dict | None = None, *, processes: bool = False):
        overrides = overrides or {}
        graph = (ProcessGraph(overrides, tmp_path / f"graph{len(started)}.log") if processes
                 else InProcessGraph(overrides))
        started.append(graph)
        return graph

    yield start
    for graph in reversed(started):
        graph.close()


@pytest.fixture
def swing(twokpi_graph):
    """`swing(maneuver, overrides=None, processes=False, **request)`: the judged summary
    of `maneuver` on a graph of those overrides (started at the first such swing)."""
    graphs: dict = {}

    def run(maneuver: str, *, overrides: dict | None = None, processes: bool = False,
            **request) -> dict:
        key = (repr(sorted((overrides or {}).items())), processes)
        if key not in graphs:
            graphs[key] = twokpi_graph(overrides, processes=processes)
        return graphs[key].swing(maneuver, **request)

    return run
