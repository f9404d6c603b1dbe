"""twokpi-sweep on real Dask: a LocalCluster, and a scheduler and workers started by hand.

The same 6 short Monte-Carlo cases throughout, run once in this process for reference:
on 2 local workers, through the CLI on an external scheduler, and with one of its
workers SIGKILLed mid-case, every case's figures must equal the in-process ones
exactly. A sweep interrupted with SIGINT and started again runs only what was missing.
Bad addresses, parameters and values end in one line and exit code 2.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess

import psutil
import pytest
from daskcluster import (
    SHORT,
    SHORT_ARGS,
    processes,
    run_sweep,
    start_cluster,
    stored_lines,
    sweep_args,
    wait_for_file,
)
from twokpi.sweep.case_run import plan_reference, run_case
from twokpi.sweep.cases import MonteCarloRanges, monte_carlo_cases
from twokpi.sweep.runner import dask_client, run_cases

SEED = 11
N_CASES = 6
MC_ARGS = ["monte-carlo", "--runs", str(N_CASES), "--seed", str(SEED), *SHORT_ARGS]


def cases() -> list[dict]:
    return monte_carlo_cases(N_CASES, SEED, MonteCarloRanges(), SHORT)


def same(a: dict, b: dict) -> bool:
    """Figures equal, NaN equal to NaN (a run lost before the hold has no hold angle)."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a)


@pytest.fixture(scope="module")
def in_process() -> dict[str, dict]:
    """{case id: figures} of the 6 cases run here, one after the other."""
    ref = plan_reference(SHORT["hold"])
    return {c["id"]: run_case(c["params"], ref)["figures"] for c in cases()}


def assert_figures(doc: dict, in_process: dict) -> None:
    assert set(doc["cases"]) == set(in_process)
    for case_id, figures in in_process.items():
        assert same(doc["cases"][case_id]["figures"], figures), case_id


@pytest.mark.slow
def test_local_cluster_of_two_workers_equals_in_process(in_process):
    got = {}
    with dask_client(workers=2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        given_up = run_cases(client, cases(), lambda c, r: got.__setitem__(c["id"], r))
    assert given_up == []
    assert set(got) == set(in_process)
    for case_id, figures in in_process.items():
        assert same(got[case_id]["figures"], figures), case_id


@pytest.mark.slow
def test_only_worker_killed_mid_case_the_plan_is_sent_again(in_process):
    """A local cluster of one worker: killed while it runs a case, the nanny restarts it,
    and the plan, whose only copy it held, is broadcast again."""
    got = {}
    with dask_client(workers=1) as client:
        (pid,) = client.run(os.getpid).values()

        def arrived(case, result):
            if not got:  # the worker has gone on to the next case: kill it there
                os.kill(pid, signal.SIGKILL)
            got[case["id"]] = result

        given_up = run_cases(client, cases(), arrived)
        assert pid not in client.run(os.getpid).values()  # a new worker did the rest
    assert given_up == []
    assert set(got) == set(in_process)
    for case_id, figures in in_process.items():
        assert same(got[case_id]["figures"], figures), case_id


@pytest.mark.slow
def test_external_scheduler_same_results(in_process, tmp_path):
    with processes() as procs:
        address, _, _ = start_cluster(procs, tmp_path)
        out = tmp_path / "mc.json"
        proc = run_sweep(*MC_ARGS, "--scheduler", address, out=out)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc["run"]["cluster"].startswith("2 workers at tcp://127.0.0.1:")
    assert_figures(doc, in_process)
    assert doc["summary"]["runs"] == N_CASES and doc["summary"]["missing"] == []


@pytest.mark.slow
def test_worker_killed_mid_case_the_sweep_completes(in_process, tmp_path):
    from distributed import Client

    out = tmp_path / "mc.json"
    with processes() as procs:
        address, scheduler_file, workers = start_cluster(procs, tmp_path)
        with Client(address, set_as_default=False) as client:  # ready before the sweep
            by_address = {info["name"]: addr
                          for addr, info in client.scheduler_info()["workers"].items()}
            sweep = procs.start(sweep_args(*MC_ARGS, "--scheduler-file", str(scheduler_file),
                                           out=out),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            wait_for_file(out.with_suffix(".jsonl"), proc=sweep)  # the first case is in
            busy = {w for w, keys in client.processing().items() if keys}
        assert busy, "no worker is running a case: nothing to kill mid-case"
        victim = next(i for i in range(len(workers)) if by_address[f"w{i}"] in busy)
        workers[victim].send_signal(signal.SIGKILL)
        stdout, stderr = sweep.communicate(timeout=600)
        assert workers[victim].wait(timeout=30) == -signal.SIGKILL
    assert sweep.returncode == 0, stderr
    doc = json.loads(out.read_text())
    assert_figures(doc, in_process)  # every case, the rerun one with the same figures


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_rerunning(tmp_path):
    out = tmp_path / "grid.json"
    args = ["grid", "--vary", "loop_tau=0.066,0.05,0.033", "--vary", "mass=0.95,1.05",
            "--workers", "1", *SHORT_ARGS]
    with processes() as procs:
        sweep = procs.start(sweep_args(*args, out=out), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
        wait_for_file(out.with_suffix(".jsonl"), proc=sweep)
        sweep.send_signal(signal.SIGINT)
        _, stderr = sweep.communicate(timeout=120)
        assert sweep.returncode == 130, stderr
        assert "interrupted" in stderr and "Traceback" not in stderr
        # the local cluster goes with it: its processes end on their own, none is left
        left = [p for p in psutil.process_iter(["pid", "status"])
                if _pgid(p.pid) == sweep.pid and p.info["status"] != psutil.STATUS_ZOMBIE]
        assert psutil.wait_procs(left, timeout=30)[1] == []
    first = stored_lines(out)
    assert 1 <= len(first) < 6 and not out.exists()
    proc = run_sweep(*args, out=out)
    assert proc.returncode == 0, proc.stderr
    lines = stored_lines(out)
    ids = [r["id"] for r in lines]
    assert len(ids) == len(set(ids)) == 6  # each case ran once over the two starts
    assert lines[:len(first)] == first  # the first start's results were kept as they were
    doc = json.loads(out.read_text())
    assert doc["run"]["reused"] == len(first) and doc["run"]["ran"] == 6 - len(first)
    assert set(doc["cases"]) == {f"loop_tau={t},mass={m}" for t in ("0.066", "0.05", "0.033")
                                 for m in ("0.95", "1.05")}
    assert doc["cases"]["loop_tau=0.05,mass=1.05"]["params"]["loop_tau"] == 0.05
    assert doc["summary"]["by_parameter"]["mass"]["0.95"]["runs"] == 3


def _pgid(pid: int) -> int | None:
    try:
        return os.getpgid(pid)
    except OSError:
        return None


@pytest.mark.parametrize("args, message", [
    (["monte-carlo", "--scheduler", "localhost:8786"], "bad scheduler address"),
    (["monte-carlo", "--set", "masss=1.1"], "unknown parameter 'masss'"),
    (["grid", "--vary", "wind=1,2"], "unknown parameter 'wind'"),
    (["grid", "--vary", "mass=heavy"], "mass=heavy: not a number"),
    (["grid", "--vary", "friction=-0.1"], "friction=-0.1: must be >= 0"),
    (["grid", "--vary", "velocity_loop=none"], "choose one of"),
    (["monte-carlo", "--set", "loop_tau"], "expected PARAM=VALUE"),
    (["monte-carlo", "--runs", "0"], "--runs 0"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, message):
    proc = run_sweep(*args, out=tmp_path / "x.json", timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and message in proc.stderr, proc.stderr
    assert not any(tmp_path.iterdir())  # nothing written


def test_out_a_directory_one_line_exit_2(tmp_path):
    proc = run_sweep("grid", "--vary", "mass=1", out=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "expected a results file" in proc.stderr
    assert not any(tmp_path.iterdir())


def test_out_of_another_sweep_one_line_exit_2(tmp_path):
    from twokpi.sweep.cases import grid_cases
    from twokpi.sweep.store import ResultStore

    out = tmp_path / "x.json"
    with ResultStore(out) as store:  # mass=1 done before, with another loop_tau
        store.add(grid_cases({"mass": [1.0]}, {"loop_tau": 0.05})[0],
                  {"figures": {"success": True}, "wall_s": 0.1})
    before = out.with_suffix(".jsonl").read_text()
    proc = run_sweep("grid", "--vary", "mass=1,1.1", out=out, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "other loop_tau" in proc.stderr, proc.stderr
    assert out.with_suffix(".jsonl").read_text() == before and not out.exists()


def test_missing_scheduler_file_one_line_exit_2(tmp_path):
    proc = run_sweep("grid", "--vary", "mass=1", "--scheduler-file", str(tmp_path / "none"),
                     out=tmp_path / "x.json", timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "no scheduler address in" in proc.stderr
    assert not (tmp_path / "x.jsonl").exists()


def test_unreachable_scheduler_one_line_exit_2(tmp_path):
    import socket

    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = run_sweep("grid", "--vary", "mass=1", "--scheduler", f"tcp://127.0.0.1:{port}",
                     "--connect-timeout", "1", out=tmp_path / "x.json", timeout=120)
    assert proc.returncode == 2
    last = proc.stderr.strip().splitlines()[-1]
    assert "cannot reach" in last and "Traceback" not in proc.stderr, proc.stderr
    assert not any(tmp_path.iterdir())
