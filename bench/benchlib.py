"""What every benchmark script shares: ROS environment, results JSON, tables.

Each script under bench/ is one command (`python bench/<name>.py [--smoke]`) that
writes bench/results/<name>.json (git-ignored) and prints a short table. The JSON
always holds "benchmark", "smoke", "command", "machine" (CPU, cores, Python, load at
the start: the figures depend on them) and "results".

ROS: every rclpy process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
ROS_DOMAIN_ID of its own. `ros_environment()` keeps a ROS_DOMAIN_ID already set (the
test suite sets one), else claims a free one with the same lock files as the tests
(twokpi.rosdomain), so a benchmark and a test run never share a domain. The progress
bar of long runs is twokpi.progress.Progress.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent
RESULTS_DIR = BENCH_DIR / "results"
_domain_lock = None  # the DomainLock this process holds
_LOAD_AT_START = os.getloadavg()  # when the benchmark's process started


# -- ROS environment -----------------------------------------------------------------
def ros_environment() -> int:
    """Loopback discovery and a domain id of this process's own; returns the id."""
    global _domain_lock
    from twokpi.rosenv import apply_ros_defaults
    from twokpi_bringup.domain import take_domain

    apply_ros_defaults()
    # held for the life of the process; the user's ROS_DOMAIN_ID is used as is
    domain_id, _domain_lock = take_domain(
        "benchmark", say=lambda line: print(line, file=sys.stderr, flush=True))
    return domain_id


# -- command line --------------------------------------------------------------------
def parser(name: str, description: str) -> argparse.ArgumentParser:
    """The options every benchmark has: --smoke and --results-dir."""
    p = argparse.ArgumentParser(prog=f"bench/{name}.py", description=description)
    p.add_argument("--smoke", action="store_true",
                   help="a few seconds' version (the test suite runs it): same JSON keys, "
                        "figures not meaningful")
    p.add_argument("--results-dir", type=Path, default=RESULTS_DIR,
                   help=f"where {name}.json (and any plot) goes (default bench/results/)")
    return p


# -- machine ---------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info() -> dict:
    return {"nproc": os.cpu_count(), "cpu_model": cpu_model(),
            "python": platform.python_version(), "platform": platform.platform(),
            "loadavg_at_start": list(_LOAD_AT_START), "loadavg_at_end": list(os.getloadavg()),
            "note": "figures depend on the other work running on the machine"}


# -- results ---------------------------------------------------------------------------
def write_results(name: str, args, results: dict, extra: dict | None = None) -> Path:
    """bench/results/<name>.json with the machine and the command; returns its path."""
    out_dir = Path(args.results_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.json"
    doc = {"benchmark": name, "smoke": bool(args.smoke),
           "command": " ".join(shlex.quote(a) for a in ["python", *sys.argv]),
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": machine_info(),
           **(extra or {}), "results": results}
    path.write_text(json.dumps(doc, indent=2, default=_jsonable) + "\n")
    return path


def _jsonable(x):
    try:
        import numpy as np

        if isinstance(x, np.generic):
            return x.item()
        if isinstance(x, np.ndarray):
            return x.tolist()
    except ImportError:
        pass
    return str(x)


def table(headers: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A plain text table, columns right-aligned but the first."""
    rows = [[_cell(c) for c in r] for r in rows]
    widths = [max(len(str(h)), *(len(r[i]) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(headers)]
    line = lambda cells: "  ".join(  # noqa: E731
        (c.ljust(w) if i == 0 else c.rjust(w)) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([line([str(h) for h in headers]), line(["-" * w for w in widths]),
                      *(line(r) for r in rows)])


def _cell(c) -> str:
    if isinstance(c, float):
        if c != c:
            return "nan"
        return f"{c:.3g}" if abs(c) < 1e-2 or abs(c) >= 1e4 else f"{c:.3f}".rstrip("0").rstrip(".")
    return str(c)


# -- processes ---------------------------------------------------------------------------
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a process so far (None once it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime


def machine_cpu() -> tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine so far, all cores.

    Busy is the sum over every process of its own and its reaped children's CPU time
    (/proc/<pid>/stat), which the kernel scales to the scheduler's exact run time. The
    per-core counters of /proc/stat are sampled at each tick instead, and with HZ = 250
    the tick has the graph's 4 ms period: the samples alias with the nodes' wake-ups
    and read the graph's work as anything from none to twice what it is (seen: "other
    work" 0 to 1 core with nothing else running; 0.14 cores busy under a graph using
    0.49). Steal still comes from /proc/stat (the hypervisor's clock, per tick)."""
    busy = 0
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            fields = Path(entry.path, "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile: its parent's reaped-children time has it
            continue
        busy += sum(int(x) for x in fields[11:15])  # utime, stime, cutime, cstime
    steal = int(Path("/proc/stat").read_text().split("\n", 1)[0].split()[8])
    return busy / CLOCK_TICKS, steal / CLOCK_TICKS


def machine_load(before: tuple, after: tuple, wall: float, ours: float) -> dict:
    """Cores busy on the machine between two machine_cpu() readings, and how many of
    them went to other work than `ours` (cores used by the benchmark's processes)."""
    busy = (after[0] - before[0]) / wall
    return {"machine_busy_cores": busy, "other_work_cores": max(0.0, busy - ours),
            "steal_cores": (after[1] - before[1]) / wall}


def thread_cpu_snapshot(procs: dict) -> dict[str, dict[int, tuple[str, float]]]:
    """{process: {tid: (thread name, CPU seconds)}} of the graph's processes."""
    out = {}
    for name, p in procs.items():
        threads = {}
        try:
            tids = [int(t) for t in os.listdir(f"/proc/{p.pid}/task")]
        except OSError:
            tids = []
        for tid in tids:
            try:
                comm = Path(f"/proc/{p.pid}/task/{tid}/comm").read_text().strip()
                fields = Path(f"/proc/{p.pid}/task/{tid}/stat").read_text().rsplit(")", 1)[1]
            except OSError:
                continue
            f = fields.split()
            threads[tid] = (comm, (int(f[11]) + int(f[12])) / CLOCK_TICKS)
        out[name] = threads
    return out


def thread_cpu_share(before: dict, after: dict, wall: float, top: int = 4) -> dict:
    """{process: {thread name: share of a core}} of each process's `top` busiest threads
    between two thread_cpu_snapshot()s (threads of one name are summed)."""
    out = {}
    for proc, threads in after.items():
        shares: dict[str, float] = {}
        for tid, (comm, secs) in threads.items():
            secs0 = before.get(proc, {}).get(tid, (comm, 0.0))[1]
            shares[comm] = shares.get(comm, 0.0) + (secs - secs0) / wall
        out[proc] = dict(sorted(shares.items(), key=lambda kv: -kv[1])[:top])
    return out


def deadline_run_counts(load: dict, limit: float = 0.05) -> bool:
    """A real-time run counts for the deadline goals only if the machine's steal and
    other work stayed under `limit` cores."""
    return bool(load) and load["steal_cores"] + load["other_work_cores"] < limit


def cpu_snapshot(procs: dict) -> dict[str, float | None]:
    """{node: CPU seconds} of the graph's processes (Graph.procs)."""
    return {name: cpu_seconds(p.pid) for name, p in procs.items()}


def cpu_share(before: dict, after: dict, wall: float) -> dict[str, float]:
    """{node: fraction of one core} between two snapshots `wall` seconds apart."""
    return {n: (after[n] - before[n]) / wall for n in before
            if before.get(n) is not None and after.get(n) is not None and wall > 0}


def print_machine_load(load: dict | None) -> None:
    """The line on how busy the machine was during a graph run (machine_load's dict)."""
    if load:
        print(f"machine during the run: {load['machine_busy_cores']:.2f} of "
              f"{os.cpu_count()} cores busy, {load['other_work_cores']:.2f} of them "
              f"other work than this benchmark (steal {load['steal_cores']:.2f})")


# -- graph runs ------------------------------------------------------------------------
def add_graph_options(p: argparse.ArgumentParser) -> None:
    """--group / --no-groups / --mlock of the graph benchmarks (as twokpi-graph's)."""
    p.add_argument("--group", action="append", default=None, metavar="NODE,NODE",
                   help="nodes sharing a process (repeatable; default: the YAML's "
                        "twokpi_graph process_groups)")
    p.add_argument("--no-groups", action="store_true", help="a process per node")
    p.add_argument("--mlock", action="store_true",
                   help="lock the node processes' memory (TWOKPI_MLOCK=1)")
    p.add_argument("--set", action="append", default=[], metavar="NODE:PARAM:=VALUE",
                   help="override a node's parameter, as twokpi-graph --set "
                        "(e.g. sim:clock_period:=0.004)")


def graph_groups(args):
    """The process groups asked for on the command line (None: the YAML's)."""
    from twokpi_bringup.graph import parse_groups

    if args.mlock:
        os.environ["TWOKPI_MLOCK"] = "1"  # inherited by the node processes
    if args.no_groups:
        return ()
    return None if args.group is None else parse_groups(args.group)


def graph_overrides(args) -> dict:
    """The --set overrides as Graph.overrides."""
    from twokpi_bringup.graph import overrides_from

    return overrides_from(args.set)


def print_graph_cpu(run) -> None:
    """CPU of each process of a graph run and its busiest threads."""
    rows = []
    for name, share in sorted(run.cpu.items()):
        threads = ", ".join(f"{t} {c:.2f}" for t, c in run.threads.get(name, {}).items()
                            if c >= 0.005)
        rows.append((name, share, threads))
    rows.append(("(bench probe)", run.cpu_bench, ""))
    print(table(("process", "CPU (share of a core)", "busiest threads"), rows))


def print_deadline_verdict(counts: bool, goals_met: dict, limit: float) -> None:
    if counts:
        print("this run counts for the deadline goals (steal + other work < "
              f"{limit:g} cores): " + ", ".join(f"{k} {'met' if v else 'MISSED'}"
                                                for k, v in goals_met.items()))
    else:
        print(f"this run does NOT count for the deadline goals: steal + other work were "
              f"not under {limit:g} cores (CPU per simulated second still counts: "
              f"{'met' if goals_met.get('cpu_per_sim_second') else 'MISSED'})")

