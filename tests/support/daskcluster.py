"""A real Dask cluster for the sweep tests: `dask scheduler` and `dask worker` processes
on loopback, as a user starts them by hand, and the ways to run `twokpi-sweep`.

Every process runs in a session of its own and is killed with its whole group when the
test ends, whether it passed or not (`processes` below is the one place that knows
them). The scheduler's port is chosen by the OS (--port 0) and read back from its
--scheduler-file.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

BIN = Path(sys.executable).parent
SWEEP = str(BIN / "twokpi-sweep")
#: A short manoeuvre: the tests check what runs where, not how well it holds.
SHORT = {"hold": 0.5, "t_after": 0.3}
SHORT_ARGS = ["--hold", "0.5", "--set", "t_after=0.3", "--no-plot"]
STARTUP_TIMEOUT = 120.0  # s, a shared loaded machine starts Python processes slowly


class Processes:
    """Child processes of one test, each in its own process group (the test's session, so
    that its nice holds for them); kill_all() ends them."""

    def __init__(self):
        self.procs: list[subprocess.Popen] = []

    def start(self, args: list[str], **kw) -> subprocess.Popen:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
               **kw.pop("env", {})}
        proc = subprocess.Popen(args, process_group=0, env=env, **kw)
        self.procs.append(proc)
        return proc

    def kill_all(self) -> None:
        for proc in self.procs:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for proc in self.procs:
            proc.wait(timeout=30)


@contextmanager
def processes():
    procs = Processes()
    try:
        yield procs
    finally:
        procs.kill_all()


def wait_for_file(path: Path, timeout: float = STARTUP_TIMEOUT, proc=None) -> None:
    """Until `path` exists and is not empty (fails early if `proc` exits first)."""
    deadline = time.monotonic() + timeout
    while not (path.exists() and path.stat().st_size > 0):
        assert proc is None or proc.poll() is None, f"{proc.args} exited with {proc.returncode}"
        assert time.monotonic() < deadline, f"no {path} after {timeout} s"
        time.sleep(0.05)


def start_cluster(procs: Processes, tmp_path: Path, n_workers: int = 2):
    """A scheduler and n single-threaded workers without nanny (a killed worker stays
    dead) on 127.0.0.1; returns the address, the scheduler file and the worker
    processes, once they have all joined."""
    from distributed import Client

    scheduler_file = tmp_path / "scheduler.json"
    sched = procs.start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                         "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for_file(scheduler_file, proc=sched)
    address = json.loads(scheduler_file.read_text())["address"]
    workers = [procs.start([str(BIN / "dask"), "worker", address, "--nthreads", "1",
                            "--no-nanny", "--host", "127.0.0.1", "--no-dashboard",
                            "--name", f"w{i}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
               for i in range(n_workers)]
    with Client(address, timeout=STARTUP_TIMEOUT, set_as_default=False) as client:
        client.wait_for_workers(n_workers, timeout=STARTUP_TIMEOUT)
    return address, scheduler_file, workers


def sweep_args(*args, out: Path) -> list[str]:
    return [SWEEP, *args, "--out", str(out)]


def run_sweep(*args, out: Path, timeout: float = 600.0) -> subprocess.CompletedProcess:
    """twokpi-sweep to its end (its own process group, killed with it on a timeout)."""
    with processes() as procs:
        proc = procs.start(sweep_args(*args, out=out), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
        stdout, stderr = proc.communicate(timeout=timeout)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def stored_lines(out: Path) -> list[dict]:
    """The records of the sweep's .jsonl log, in the order they were written."""
    log = out.with_suffix(".jsonl")
    if not log.exists():
        return []
    return [json.loads(line) for line in log.read_text().splitlines()]
