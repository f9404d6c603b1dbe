"""Robustness, the paper's central claim: the pendulum loop needs only g and l_H.

A seeded Monte-Carlo of up_hold_down (paper Fig. 3: swing up, hold, swing down) on the
harness (harness.closed_loop.run_maneuver: the pure modules against the pybullet
plant), where the simulated robot differs from the controllers' nominal model:
- each manipulator link's mass and inertia scaled by its own factor, uniform in
  [1 − m, 1 + m] (--mass-error, default 0.30);
- viscous joint friction on the actuated joints, uniform in [0, --friction] N·m·s/rad;
- Gaussian encoder noise on the angles the encoders see, σ uniform in
  [0, --noise] counts of the arm encoders (0.000314 rad);
- a sensor-to-torque latency, a whole number of ms in [0, --latency];
- the pendulum starting off the vertical by up to --tilt degrees, in a random
  direction.
Success: within 2° of upright for the whole hold, and within 2° of hanging at the end.
Then each factor alone (the others nominal) is swept to where it breaks. --loop-tau
changes the joint velocity loop's time constant (paper: 66 ms) and --velocity-loop the
loop itself, to show which loop limits the robustness. Runs are seeded (--seed): the
same command gives the same figures. The cases, their runs and the figures are those
of `twokpi-sweep monte-carlo` (twokpi.sweep), here on a local Dask cluster of
--workers processes, with a progress bar on stderr. Writes robustness.json,
robustness_sweep.png and robustness_mc.png.
"""

from __future__ import annotations

import argparse
import time

import benchlib
from twokpi.analysis.outcome import TOLERANCE_DEG
from twokpi.sweep import plots, summary
from twokpi.sweep.cases import MonteCarloRanges, grid_cases, monte_carlo_cases
from twokpi.sweep.params import PARAMETERS, ParameterError, defaults, format_value
from twokpi.sweep.runner import dask_client, run_with_progress

NAME = "robustness"
NOMINAL = {k: PARAMETERS[k].default  # the nominal robot
           for k in ("mass", "inertia", "friction", "noise_counts", "latency_ms", "tilt_deg")}
SWEEPS = {  # factor -> values (the nominal one included), full run
    "mass": [0.3, 0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.3, 1.4, 1.6,
             2.0],
    "inertia": [0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 6.0],
    "friction": [0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0, 2.0],
    "noise_counts": [0.0, 0.3, 0.5, 0.7, 1.0, 2.0, 3.0, 10.0],
    "latency_ms": [0.0, 2.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 32.0],
    "tilt_deg": [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 45.0],
}
SMOKE_SWEEPS = {k: [NOMINAL[k], v[-1]] for k, v in SWEEPS.items()}
LABELS = {"mass": "manipulator mass factor (all links)",
          "inertia": "manipulator inertia factor (all links)",
          "friction": "joint friction (N·m·s/rad)",
          "noise_counts": "encoder noise σ (counts of 0.000314 rad)",
          "latency_ms": "sensor-to-torque latency (ms)",
          "tilt_deg": "initial pendulum tilt (°)"}


def sweep_cases(sweeps: dict, fixed: dict) -> list[dict]:
    """The nominal case, then each factor alone at each of its other values."""
    cases = [{"id": "nominal", "kind": "nominal", "params": {**defaults(), **fixed}}]
    for factor, values in sweeps.items():
        others = [float(v) for v in values if v != NOMINAL[factor]]
        cases += [{**c, "kind": "sweep", "factor": factor}
                  for c in grid_cases({factor: others}, fixed)]
    return cases


def sweep_id(factor: str, value) -> str:
    return "nominal" if value == NOMINAL[factor] else f"{factor}={format_value(float(value))}"


def run_all(cases: list[dict], workers: int) -> dict[str, dict]:
    """{id: the case's parameters and figures, one flat row} from a local cluster."""
    out: dict[str, dict] = {}

    def arrived(case: dict, result: dict) -> None:
        meta = {k: v for k, v in case.items() if k != "params"}
        out[case["id"]] = {**meta, **case["params"], **result["figures"],
                           "wall_s": result["wall_s"]}

    with dask_client(workers=workers) as client:
        given_up = run_with_progress(client, cases, arrived, label=NAME)
    if given_up:
        raise SystemExit(f"cases given up after killing workers: "
                         f"{', '.join(c['id'] for c in given_up)}")
    return out


def breaking_points(sweeps: dict, by_id: dict) -> dict:
    """Per factor: the range of swept values around nominal that all succeed, and the
    first failing values below and above it."""
    out = {}
    for factor, values in sweeps.items():
        vals = sorted(values)
        ok = {v: by_id[sweep_id(factor, v)]["success"] for v in vals}
        i0 = vals.index(NOMINAL[factor])
        lo = i0
        while lo > 0 and ok[vals[lo - 1]]:
            lo -= 1
        hi = i0
        while hi < len(vals) - 1 and ok[vals[hi + 1]]:
            hi += 1
        out[factor] = {"holds_from": vals[lo], "holds_to": vals[hi],
                       "fails_below": vals[lo - 1] if lo > 0 else None,
                       "fails_above": vals[hi + 1] if hi < len(vals) - 1 else None}
    return out


def _law(name: str):
    """An argparse type: a law's name, checked as the sweeps check it (core/plugins.py)."""
    def parse(text: str) -> str:
        try:
            return PARAMETERS[name].parse(text)
        except ParameterError as err:
            raise argparse.ArgumentTypeError(str(err)) from None
    return parse


def main(argv=None) -> int:
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=60, help="Monte-Carlo runs (default 60)")
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--hold", type=float, default=3.0, help="s upright (default 3, paper)")
    p.add_argument("--mass-error", type=float, default=0.30)
    p.add_argument("--friction", type=float, default=0.1, help="N·m·s/rad (default 0.1)")
    p.add_argument("--noise", type=float, default=0.5, help="counts (default 0.5)")
    p.add_argument("--latency", type=float, default=4.0, help="ms (default 4)")
    p.add_argument("--tilt", type=float, default=5.0, help="degrees (default 5)")
    p.add_argument("--loop-tau", type=float, default=0.066,
                   help="time constant of the joint velocity loop, s (default 0.066, paper)")
    p.add_argument("--velocity-loop", type=_law("velocity_loop"), default="paper",
                   help="the joint velocity loop, by the joint controller's name for it "
                        "(default paper; docs/extending.md)")
    p.add_argument("--pendulum-law", type=_law("pendulum_law"), default="paper",
                   help="the pendulum law, by the pendulum controller's name for it "
                        "(default paper; docs/extending.md)")
    p.add_argument("--no-sweep", action="store_true")
    p.add_argument("--no-plot", action="store_true")
    args = p.parse_args(argv)
    ranges = MonteCarloRanges(args.mass_error, args.friction, args.noise, args.latency,
                              args.tilt)
    try:
        ranges.check()
    except ValueError as exc:
        p.error(str(exc))
    runs, hold, t_after = (4, 0.5, 0.6) if args.smoke else (args.runs, args.hold, 1.0)
    sweeps = {} if args.no_sweep else (SMOKE_SWEEPS if args.smoke else SWEEPS)
    fixed = {"hold": hold, "t_after": t_after, "loop_tau": args.loop_tau,
             "velocity_loop": args.velocity_loop, "pendulum_law": args.pendulum_law}
    cases = [{**c, "kind": "monte_carlo"} for c in monte_carlo_cases(runs, args.seed, ranges,
                                                                      fixed)]
    cases += sweep_cases(sweeps, {**fixed, "seed": args.seed})
    start = time.monotonic()
    by_id = run_all(cases, args.workers)
    wall = time.monotonic() - start
    mc = [by_id[c["id"]] for c in cases if c["kind"] == "monte_carlo"]
    results = {
        "maneuver": "up_hold_down", "hold_s": hold, "seed": args.seed,
        "tolerance_deg": TOLERANCE_DEG, "wall_s": wall, "workers": args.workers,
        "loop_tau_s": args.loop_tau, "velocity_loop": args.velocity_loop,
        "pendulum_law": args.pendulum_law,
        "monte_carlo": {**summary.summarize(mc), "ranges": ranges.described(),
                        "failures": [r for r in mc if not r["success"]],
                        "runs_detail": mc},
        "nominal": by_id["nominal"] if sweeps else None,
    }
    if sweeps:
        results["sweeps"] = {f: [by_id[sweep_id(f, v)] for v in sorted(vals)]
                             for f, vals in sweeps.items()}
        results["breaking_points"] = breaking_points(sweeps, by_id)
    if not args.no_plot:
        args.results_dir.mkdir(parents=True, exist_ok=True)
        results["plots"] = [str(plots.plot_histograms(mc, "Monte-Carlo",
                                                      args.results_dir / f"{NAME}_mc.png"))]
        if sweeps:
            panels = {LABELS[f]: [(v, r) for v, r in zip(sorted(vals), results["sweeps"][f])]
                      for f, vals in sweeps.items()}
            results["plots"].append(str(plots.plot_factors(
                panels, "Each factor alone", args.results_dir / f"{NAME}_sweep.png")))
    path = benchlib.write_results(NAME, args, results)
    m = results["monte_carlo"]
    d = m["distribution"]
    print(f"Monte-Carlo: {m['succeeded']}/{m['runs']} succeeded ({100 * m['success_rate']:.0f} %), "
          f"seed {args.seed}, {wall:.0f} s on {args.workers} workers")
    print(benchlib.table(("figure", "p50", "p90", "max"), [
        (k, v.get("p50", float("nan")), v.get("p90", float("nan")), v.get("max", float("nan")))
        for k, v in d.items()]))
    if sweeps:
        print(benchlib.table(("factor alone", "holds from", "to", "fails at"), [
            (f, b["holds_from"], b["holds_to"],
             " / ".join(str(x) for x in (b["fails_below"], b["fails_above"]) if x is not None)
             or "-") for f, b in results["breaking_points"].items()]))
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
