"""twokpi-sweep: many up_hold_down runs on the harness, on Dask, resumable.

    twokpi-sweep monte-carlo [--runs N] [--seed S] [--hold 3] [--set PARAM=VALUE ...]
    twokpi-sweep grid --vary PARAM=v1,v2,... [--vary ...] [--set PARAM=VALUE ...]
    common: [--out FILE.json] [--workers N | --scheduler tcp://HOST:PORT | --scheduler-file F]

Bad input gives one line on stderr and exit code 2; Ctrl-C keeps every finished case
(exit 130) and the same command resumes. docs/sweeps.md has the details.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import sys
import time
from pathlib import Path

from twokpi.analysis.outcome import TOLERANCE_DEG
from twokpi.core import plugins
from twokpi.sweep import cases as sweep_cases
from twokpi.sweep import plots, summary
from twokpi.sweep.case_run import MANEUVER
from twokpi.sweep.params import PARAMETERS, ParameterError, parse_set, parse_vary
from twokpi.sweep.runner import (
    CONNECT_TIMEOUT,
    ClusterUnreachable,
    RunnerError,
    address_in,
    check_address,
    dask_client,
    describe,
    run_with_progress,
)
from twokpi.sweep.store import ResultStore, StoreError

PROG = "twokpi-sweep"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + message
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parameter_list() -> str:
    return "parameters (--set, --vary):\n" + "\n".join(
        f"  {p.name:<14s}{p.help} (default {p.default}"
        + (f"; one of {', '.join(plugins.names(p.law))} or module:Class)" if p.law else ")")
        for p in PARAMETERS.values())


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", type=Path, default=None, metavar="FILE.json",
                        help="results (default sweep-<command>.json); FILE.jsonl beside it "
                             "fills as cases finish, and a sweep started again with the "
                             "same --out runs only the missing cases")
    common.add_argument("--set", action="append", default=[], metavar="PARAM=VALUE",
                        help="a parameter for every case (repeatable)")
    common.add_argument("--hold", type=float, default=None, metavar="S",
                        help="time held upright, s (default 3, the paper's); = --set hold=S")
    where = common.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help=f"worker processes of the local cluster (default: one per "
                            f"core, {os.cpu_count()} here)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on this existing Dask scheduler instead")
    where.add_argument("--scheduler-file", metavar="FILE",
                       help="run on the scheduler that wrote FILE (dask scheduler "
                            "--scheduler-file, dask-jobqueue, dask-mpi)")
    common.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT, metavar="S",
                        help=f"give up on an unreachable scheduler after S s "
                             f"(default {CONNECT_TIMEOUT:g})")
    common.add_argument("--no-plot", action="store_true", help="no PNG beside --out")

    p = _Parser(prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
                description="Run the up_hold_down manoeuvre (paper Fig. 3) many times on the "
                            "harness (controllers against the pybullet plant), with the plant "
                            "off the nominal model or the controllers retuned, on Dask: a "
                            "local cluster by default, or an existing one.",
                epilog=_parameter_list() + "\n\nExit codes: 0 done, 1 the sweep could not "
                       "finish (lost cluster, a case that kills workers), 2 bad input, "
                       "130 interrupted (the same command resumes).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           parser_class=_Parser)
    mc = sub.add_parser("monte-carlo", parents=[common],
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        help="seeded Monte-Carlo of the robustness study",
                        description="N seeded runs, each link's mass and inertia off by its "
                                    "own factor, friction, encoder noise, latency and an "
                                    "initial tilt drawn from the ranges below (those of "
                                    "bench/bench_robustness.py); a --set of a drawn "
                                    "parameter fixes it for all.",
                        epilog=_parameter_list())
    ranges = sweep_cases.MonteCarloRanges()
    mc.add_argument("--runs", type=int, default=60, help="number of runs (default 60)")
    mc.add_argument("--seed", type=int, default=2024, help="seed of the draws (default 2024)")
    mc.add_argument("--mass-error", type=float, default=ranges.mass_error, metavar="M",
                    help=f"link mass and inertia factors in [1-M, 1+M] (default "
                         f"{ranges.mass_error:g})")
    mc.add_argument("--friction", type=float, default=ranges.friction, metavar="B",
                    help=f"joint friction in [0, B] N·m·s/rad (default {ranges.friction:g})")
    mc.add_argument("--noise", type=float, default=ranges.noise, metavar="C",
                    help=f"encoder noise σ in [0, C] counts (default {ranges.noise:g})")
    mc.add_argument("--latency", type=float, default=ranges.latency, metavar="MS",
                    help=f"latency, whole ms in [0, MS] (default {ranges.latency:g})")
    mc.add_argument("--tilt", type=float, default=ranges.tilt, metavar="DEG",
                    help=f"initial tilt in [0, DEG] degrees (default {ranges.tilt:g})")
    grid = sub.add_parser("grid", parents=[common],
                          formatter_class=argparse.RawDescriptionHelpFormatter,
                          help="every combination of the given values",
                          description="Every combination of the --vary values, the other "
                                      "parameters at --set or their defaults (the nominal "
                                      "robot, the paper's controller).",
                          epilog=_parameter_list())
    grid.add_argument("--vary", action="append", default=[], required=True,
                      metavar="PARAM=v1,v2,...", help="values of a parameter (repeatable)")
    grid.add_argument("--seed", type=int, default=None, metavar="S",
                      help="seed of the plant's encoder noise (default 2024); = --set seed=S")
    return p


def _fixed(args) -> dict:
    """--set, with --hold and (grid) --seed folded in; each parameter given once."""
    fixed = parse_set(args.set)
    sugar = {"hold": args.hold}
    if args.command == "grid":
        sugar["seed"] = args.seed
    for name, value in sugar.items():
        if value is None:
            continue
        if name in fixed:
            raise ParameterError(f"{name} given twice (--{name} and --set {name}=)")
        fixed[name] = PARAMETERS[name].parse(str(value))
    return fixed


def build(args) -> tuple[list[dict], dict]:
    """The cases and what defines the sweep (for the results file)."""
    fixed = _fixed(args)
    if args.command == "monte-carlo":
        if args.runs < 1:
            raise ParameterError(f"--runs {args.runs}: must be >= 1")
        ranges = sweep_cases.MonteCarloRanges(args.mass_error, args.friction, args.noise,
                                              args.latency, args.tilt)
        try:
            ranges.check()
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        cases = sweep_cases.monte_carlo_cases(args.runs, args.seed, ranges, fixed)
        return cases, {"kind": "monte_carlo", "seed": args.seed,
                       "ranges": ranges.described(), "set": fixed}
    vary = parse_vary(args.vary)
    both = sorted(set(vary) & set(fixed))
    if both:
        raise ParameterError(f"{', '.join(both)} both varied and set")
    cases = sweep_cases.grid_cases(vary, fixed)
    return cases, {"kind": "grid", "vary": vary, "set": fixed}


def _machine(load_start) -> dict:
    return {"nproc": os.cpu_count(), "loadavg_at_start": list(load_start),
            "loadavg_at_end": list(os.getloadavg())}


def final_document(cases: list[dict], store: ResultStore, definition: dict,
                   run: dict, plot: bool) -> dict:
    """FILE.json: the sweep, its summary, every case by id, the plots."""
    records = [store.records[c["id"]] for c in cases if c["id"] in store.records]
    figures = [r["figures"] for r in records]
    doc_summary = summary.summarize(figures)
    doc_summary["failed"] = [r["id"] for r in records if not r["figures"]["success"]]
    doc_summary["errors"] = {r["id"]: r["figures"]["error"] for r in records
                             if "error" in r["figures"]}
    doc_summary["missing"] = [c["id"] for c in cases if c["id"] not in store.records]
    if definition["kind"] == "grid":
        doc_summary["by_parameter"] = summary.by_parameter(
            [r["params"] for r in records], figures, list(definition["vary"]))
    doc = {"sweep": {"maneuver": MANEUVER, "tolerance_deg": TOLERANCE_DEG,
                     "cases": len(cases), **definition},
           "summary": doc_summary, "run": run,
           "cases": {r["id"]: {k: v for k, v in r.items() if k != "id"} for r in records}}
    if plot and records:
        stem = store.out.with_suffix("")
        if definition["kind"] == "grid":
            panels = {name: [(r["params"][name], r["figures"]) for r in records]
                      for name in definition["vary"]}
            paths = [plots.plot_factors(panels, "Grid", Path(f"{stem}_grid.png"))]
        else:
            paths = [plots.plot_histograms(figures, "Monte-Carlo", Path(f"{stem}_hist.png"))]
        doc["plots"] = [str(p) for p in paths]
    return doc


def _report(doc: dict, path: Path) -> None:
    s = doc["summary"]
    d = s["distribution"]["max_angle_hold_deg"]
    angles = (f"; max angle in the hold p50 {d['p50']:.2f}°, p90 {d['p90']:.2f}°, max "
              f"{d['max']:.2f}°" if d["n"] else "")
    print(f"{s['succeeded']}/{s['runs']} succeeded ({100 * s['success_rate']:.0f} %){angles}")
    if s["errors"]:
        first = next(iter(s["errors"].items()))
        print(f"{len(s['errors'])} cases raised in the harness, e.g. {first[0]}: {first[1]}")
    if s["missing"]:
        print(f"{len(s['missing'])} cases missing (given up after killing workers); the "
              f"same command retries them")
    print(f"-> {path}")


def _interrupt(signum, frame):
    raise KeyboardInterrupt  # SIGINT and SIGTERM stop like Ctrl-C: finished cases are kept


def main(argv: list[str] | None = None) -> int:
    """Entry point of `twokpi-sweep`."""
    parser = _parser()
    args = parser.parse_args(argv)
    out = args.out or Path(f"sweep-{args.command}.json")
    try:
        if out.suffix == ".jsonl" or out.is_dir():
            raise ParameterError(f"--out {out}: expected a results file, FILE.json")
        if args.workers is not None and args.workers < 1:
            raise ParameterError(f"--workers {args.workers}: must be >= 1")
        if args.scheduler:
            check_address(args.scheduler)
        if args.scheduler_file:
            address_in(args.scheduler_file)
        cases, definition = build(args)
    except (ParameterError, ClusterUnreachable) as exc:
        parser.exit(2, f"{PROG}: error: {exc}\n")
    # SIGINT too, explicitly: Python leaves it ignored in a process started with it ignored
    # (a background job of a script), and the sweep would then never stop on it.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    # A lost scheduler is said in one line below, not in the client's reconnect tracebacks.
    logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
    load_start = os.getloadavg()
    command = " ".join(shlex.quote(a) for a in [PROG, *(sys.argv[1:] if argv is None else argv)])
    try:
        with ResultStore(out) as store:
            todo = store.missing(cases)
            run = {"command": command, "ran": 0, "reused": len(cases) - len(todo)}
            print(f"{PROG}: {len(cases)} cases, {run['reused']} already in {store.log_path}, "
                  f"{len(todo)} to run", file=sys.stderr)
            if todo:
                start = time.monotonic()
                with dask_client(args.scheduler, args.scheduler_file, args.workers,
                                 args.connect_timeout) as client:
                    run["cluster"] = describe(client)
                    run["cluster_start_s"] = time.monotonic() - start
                    print(f"{PROG}: on {run['cluster']}", file=sys.stderr)
                    start = time.monotonic()
                    try:
                        run_with_progress(client, todo, store.add)
                    finally:
                        run["ran"] = len(cases) - run["reused"] - len(store.missing(cases))
                        run["wall_s"] = time.monotonic() - start
                        run["runs_per_minute"] = 60.0 * run["ran"] / max(run["wall_s"], 1e-9)
                run["machine"] = _machine(load_start)
            doc = final_document(cases, store, definition, run, not args.no_plot)
            path = store.write_final(doc)
    except (StoreError, ClusterUnreachable, OSError) as exc:
        return _fail(2, exc)
    except RunnerError as exc:
        return _fail(1, f"{exc}; the finished cases are in {out.with_suffix('.jsonl')}, "
                        f"the same command resumes")
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted; the finished cases are in {out.with_suffix('.jsonl')}, "
              f"the same command resumes", file=sys.stderr)
        return 130
    _report(doc, path)
    return 1 if doc["summary"]["missing"] else 0


def _fail(code: int, message) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
