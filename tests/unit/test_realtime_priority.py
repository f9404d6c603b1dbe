"""Real-time priority of the control chain: TWOKPI_FIFO_PRIORITY (nodes/realtime.py), set
by `twokpi-graph --fifo` for the chain's processes only."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from capabilities import fifo_refused, unprivileged, unprivileged_refused
from twokpi.nodes.realtime import FIFO_ENV, fifo_priority, set_fifo
from twokpi_bringup.graph import REALTIME_CHAIN, REALTIME_PRIORITY, Graph, chain_priority

BIN = Path(sys.executable).parent
#: Skips on the capability itself (tests/support/capabilities.py), never on being root.
needs_fifo = pytest.mark.skipif(bool(fifo_refused()), reason=f"SCHED_FIFO: {fifo_refused()}")
needs_unprivileged = pytest.mark.skipif(bool(unprivileged_refused()),
                                        reason=unprivileged_refused())


def test_priority_text_is_checked():
    assert fifo_priority(None) == fifo_priority("") == fifo_priority("0") == 0
    assert fifo_priority("10") == 10 and fifo_priority("98") == 98
    for bad in ("x", "99", "-1", "1.5"):
        with pytest.raises(ValueError, match="expected a priority from 1 to 98"):
            fifo_priority(bad)


def test_graph_gives_the_priority_to_the_chain_only():
    graph = Graph(fifo=12, env={FIFO_ENV: "3", "X": "1"})
    for node in REALTIME_CHAIN:
        assert graph.environment((node,))[FIFO_ENV] == "12"
    assert graph.environment(("sim", "derivator"))[FIFO_ENV] == "12"
    for other in ("planner", "recorder", "view"):
        env = graph.environment((other,))
        assert FIFO_ENV not in env and env["X"] == "1"
    assert FIFO_ENV not in Graph(env={FIFO_ENV: "3"}).environment(("sim",))


def _policies(pid: int) -> set[tuple[int, int]]:
    out = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            out.add((os.sched_getscheduler(int(tid)), os.sched_getparam(int(tid)).sched_priority))
        except ProcessLookupError:
            continue
    return out


@needs_fifo
def test_set_fifo_covers_every_thread_of_a_process():
    code = "import threading, time; threading.Thread(target=time.sleep, args=(60,)).start(); " \
           "print('up', flush=True); time.sleep(60)"
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "up"
        assert len(os.listdir(f"/proc/{child.pid}/task")) == 2
        set_fifo(7, child.pid)
        assert _policies(child.pid) == {(os.SCHED_FIFO, 7)}
    finally:
        child.kill()
        child.wait()


@needs_unprivileged
def test_refusal_without_the_privilege_is_one_line(ros_env):
    """Without CAP_SYS_NICE: twokpi-graph --fifo says what is missing, exit 2, before it
    starts anything."""
    out = subprocess.run([str(BIN / "twokpi-graph"), "--fifo", "10"], capture_output=True,
                         text=True, env=ros_env, timeout=60, preexec_fn=unprivileged())
    assert out.returncode == 2, out.stderr
    assert "SCHED_FIFO priority 10 refused: it needs root, CAP_SYS_NICE" in out.stderr
    assert "Traceback" not in out.stderr and "ready" not in out.stdout


def test_bad_values_are_one_line_errors(ros_env):
    graph = subprocess.run([str(BIN / "twokpi-graph"), "--fifo", "100"], capture_output=True,
                           text=True, env=ros_env, timeout=60)
    assert graph.returncode == 2 and "expected a priority from 1 to 98" in graph.stderr
    node = subprocess.run([str(BIN / "twokpi-derivator")], capture_output=True, text=True,
                          env={**ros_env, FIFO_ENV: "high"}, timeout=60)
    assert node.returncode == 2, node.stderr
    assert f"{FIFO_ENV}: expected a priority from 1 to 98 (0: normal scheduling), " \
           "got 'high'" in node.stderr
    assert "Traceback" not in node.stderr


@needs_fifo
def test_a_node_goes_real_time_once_built_and_exits_cleanly(ros_env):
    node = subprocess.Popen([str(BIN / "twokpi-derivator")], env={**ros_env, FIFO_ENV: "5"},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        # its policy is the event: polled, as nothing else announces it
        while (os.SCHED_FIFO, 5) not in _policies(node.pid):
            assert node.poll() is None and time.monotonic() < deadline, node.stdout.read()
            time.sleep(0.05)
        assert _policies(node.pid) == {(os.SCHED_FIFO, 5)}  # DDS's threads included
        node.send_signal(signal.SIGINT)
        assert node.wait(timeout=30) == 0
    finally:
        if node.poll() is None:
            node.kill()
        node.wait()


@needs_fifo  # both sides: the priority where allowed, and without the privilege
@needs_unprivileged
def test_realtime_mode_takes_the_priority_where_allowed_and_warns_where_not(ros_env):
    assert chain_priority(None, "realtime") == REALTIME_PRIORITY
    assert chain_priority(None, "lockstep") == 0
    assert chain_priority(0, "realtime") == 0 and chain_priority(3, "lockstep") == 3
    code = ("from twokpi_bringup.graph import chain_priority; "
            "print(chain_priority(None, 'realtime'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=ros_env, timeout=60, preexec_fn=unprivileged())
    assert out.returncode == 0 and out.stdout.strip() == "0", out.stderr
    assert "warning: SCHED_FIFO priority 10 refused" in out.stderr
    assert "--fifo 0 silences this" in out.stderr


@needs_unprivileged
def test_a_command_run_without_the_privilege_is_refused_sched_fifo():
    """What the refusal tests rely on: their commands really lack the privilege."""
    code = ("from twokpi.nodes.realtime import check_fifo\n"
            "try:\n    check_fifo(10)\nexcept PermissionError as err:\n    print(err)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, preexec_fn=unprivileged())
    assert out.returncode == 0 and "SCHED_FIFO priority 10 refused" in out.stdout, out
