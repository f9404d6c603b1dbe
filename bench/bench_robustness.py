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
changes the joint velocity loop's time constant (paper: 66 ms), to show which loop
limits the robustness. Runs are
seeded (--seed): the same command gives the same figures. Two worker processes
(--workers), a progress bar on stderr. Writes robustness.json, robustness_sweep.png
and robustness_mc.png.
"""

from __future__ import annotations

import math
import multiprocessing
import time

import numpy as np

import benchlib

NAME = "robustness"
COUNT = 0.000314  # rad, resolution of the arm encoders
NOMINAL = {"mass": 1.0, "inertia": 1.0, "friction": 0.0, "noise_counts": 0.0,
           "latency_ms": 0.0, "tilt_deg": 0.0}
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
TOLERANCE_DEG = 2.0

_REFERENCES: dict = {}


def _reference(hold: float):
    if hold not in _REFERENCES:
        from twokpi.core.planner.maneuvers import plan

        _REFERENCES[hold] = plan("up_hold_down", hold_time=hold)
    return _REFERENCES[hold]


def run_case(case: dict) -> dict:
    """One closed-loop run; the case's parameters and its figures."""
    from twokpi.harness.closed_loop import run_maneuver

    ref = _reference(case["hold"])
    tilt = math.radians(case["tilt_deg"])
    azimuth = case.get("tilt_azimuth", 0.0)
    start = time.perf_counter()
    log = run_maneuver(
        ref, initial_tilt=(tilt * math.cos(azimuth), tilt * math.sin(azimuth)),
        command_latency=case["latency_ms"] / 1e3, t_after=case["t_after"],
        loop_tau=case.get("loop_tau", 0.066),
        plant_kwargs={"mass_scale": case.get("mass_links", case["mass"]),
                      "inertia_scale": case.get("inertia_links", case["inertia"]),
                      "joint_friction": case["friction"],
                      "encoder_noise": case["noise_counts"] * COUNT, "seed": case["seed"]})
    s = log.summary()
    completed = bool(log.t[-1] >= ref.duration + case["t_after"] - 0.05)
    hold_angle = s.get("max_angle_hold_deg", float("nan"))
    final = s["final_angle_from_hanging_deg"]
    success = bool(s["finite"] and completed and hold_angle < TOLERANCE_DEG
                   and final < TOLERANCE_DEG)
    return {**case, "success": success, "completed": completed,
            "max_angle_hold_deg": hold_angle, "final_angle_from_hanging_deg": final,
            "max_error_swing_up_m": s.get("max_error_swing_up", float("nan")),
            "max_error_hold_m": s.get("max_error_hold", float("nan")),
            "max_error_swing_down_m": s.get("max_error_swing_down", float("nan")),
            "wall_s": time.perf_counter() - start}


def monte_carlo_cases(n: int, seed: int, args, hold: float, t_after: float) -> list[dict]:
    cases = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        mass = rng.uniform(1 - args.mass_error, 1 + args.mass_error, 3)
        inertia = rng.uniform(1 - args.mass_error, 1 + args.mass_error, 3)
        cases.append({
            "id": f"mc{i:03d}", "kind": "monte_carlo", "hold": hold, "t_after": t_after,
            "mass": float(np.mean(mass)), "inertia": float(np.mean(inertia)),
            "mass_links": mass.tolist(), "inertia_links": inertia.tolist(),
            "friction": float(rng.uniform(0.0, args.friction)),
            "noise_counts": float(rng.uniform(0.0, args.noise)),
            "latency_ms": float(rng.integers(0, int(args.latency) + 1)),
            "tilt_deg": float(rng.uniform(0.0, args.tilt)),
            "tilt_azimuth": float(rng.uniform(0.0, 2.0 * math.pi)),
            "seed": int(rng.integers(0, 2**31))})
    return cases


def sweep_cases(sweeps: dict, seed: int, hold: float, t_after: float) -> list[dict]:
    cases = [{"id": "nominal", "kind": "nominal", "hold": hold, "t_after": t_after,
              **NOMINAL, "seed": seed}]
    for factor, values in sweeps.items():
        for v in values:
            if v == NOMINAL[factor]:
                continue
            cases.append({"id": f"{factor}={v:g}", "kind": "sweep", "factor": factor,
                          "hold": hold, "t_after": t_after, **NOMINAL, factor: float(v),
                          "seed": seed})
    return cases


def run_all(cases: list[dict], workers: int) -> dict[str, dict]:
    progress = benchlib.Progress(len(cases), "robustness")
    out: dict[str, dict] = {}
    failed = 0
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers) as pool:
        for r in pool.imap_unordered(run_case, cases):
            out[r["id"]] = r
            failed += not r["success"]
            progress.update(note=f"({failed} failed)")
    progress.close()
    return out


def breaking_points(sweeps: dict, by_id: dict) -> dict:
    """Per factor: the range of swept values around nominal that all succeed, and the
    first failing values below and above it."""
    out = {}
    for factor, values in sweeps.items():
        vals = sorted(values)
        ok = {v: by_id["nominal" if v == NOMINAL[factor] else f"{factor}={v:g}"]["success"]
              for v in vals}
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


def distribution(rows: list[dict], key: str, scale: float = 1.0) -> dict:
    a = np.array([r[key] for r in rows], float) * scale
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "p50": float(np.percentile(a, 50)),
            "p90": float(np.percentile(a, 90)), "max": float(a.max()), "mean": float(a.mean())}


def plot_sweeps(sweeps: dict, by_id: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(9.0, 5.0), dpi=80)
    for ax, (factor, values) in zip(axes.ravel(), sweeps.items()):
        vals = sorted(values)
        rows = [by_id["nominal" if v == NOMINAL[factor] else f"{factor}={v:g}"] for v in vals]
        angle = [min(r["max_angle_hold_deg"], 20.0) if np.isfinite(r["max_angle_hold_deg"])
                 else 20.0 for r in rows]
        ax.plot(vals, angle, "-", color="0.6", lw=1)
        ax.scatter(vals, angle, c=["C2" if r["success"] else "C3" for r in rows], s=22, zorder=3)
        ax.axhline(TOLERANCE_DEG, color="C3", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_ylim(0.05, 25)
        ax.set_xlabel(LABELS[factor], fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("max angle from up in the hold (°)", fontsize=7)
    fig.suptitle("Each factor alone (green: held within 2° and back down within 2°; "
                 "red: failed; capped at 20°)", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_mc(rows: list[dict], out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.8), dpi=80)
    for ax, (key, scale, label) in zip(axes, (
            ("max_angle_hold_deg", 1.0, "max angle from up in the hold (°)"),
            ("final_angle_from_hanging_deg", 1.0, "angle from hanging at the end (°)"),
            ("max_error_swing_up_m", 1e3, "max |H − H^r| in the swing-up (mm)"))):
        a = np.array([r[key] for r in rows], float) * scale
        a = a[np.isfinite(a)]
        ax.hist(a, bins=20, color="C0")
        if key != "max_error_swing_up_m":
            ax.axvline(TOLERANCE_DEG, color="C3", lw=0.8, ls="--")
        ax.set_xlabel(label, fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("runs", fontsize=7)
    ok = sum(r["success"] for r in rows)
    fig.suptitle(f"Monte-Carlo, {len(rows)} runs: {ok} succeeded", fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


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
    p.add_argument("--no-sweep", action="store_true")
    p.add_argument("--no-plot", action="store_true")
    args = p.parse_args(argv)
    runs, hold, t_after = (4, 0.5, 0.6) if args.smoke else (args.runs, args.hold, 1.0)
    sweeps = {} if args.no_sweep else (SMOKE_SWEEPS if args.smoke else SWEEPS)
    cases = monte_carlo_cases(runs, args.seed, args, hold, t_after) + \
        sweep_cases(sweeps, args.seed, hold, t_after)
    for case in cases:
        case["loop_tau"] = args.loop_tau
    start = time.monotonic()
    by_id = run_all(cases, args.workers)
    wall = time.monotonic() - start
    mc = [by_id[c["id"]] for c in cases if c["kind"] == "monte_carlo"]
    results = {
        "maneuver": "up_hold_down", "hold_s": hold, "seed": args.seed,
        "tolerance_deg": TOLERANCE_DEG, "wall_s": wall, "workers": args.workers,
        "loop_tau_s": args.loop_tau,
        "monte_carlo": {
            "runs": len(mc), "succeeded": sum(r["success"] for r in mc),
            "success_rate": sum(r["success"] for r in mc) / max(1, len(mc)),
            "ranges": {"mass_and_inertia_per_link": [1 - args.mass_error, 1 + args.mass_error],
                       "friction_N_m_s_rad": [0.0, args.friction],
                       "encoder_noise_counts": [0.0, args.noise],
                       "latency_ms": [0, int(args.latency)], "tilt_deg": [0.0, args.tilt]},
            "distribution": {
                "max_angle_hold_deg": distribution(mc, "max_angle_hold_deg"),
                "final_angle_from_hanging_deg": distribution(mc, "final_angle_from_hanging_deg"),
                "max_error_swing_up_mm": distribution(mc, "max_error_swing_up_m", 1e3),
                "max_error_hold_mm": distribution(mc, "max_error_hold_m", 1e3),
                "max_error_swing_down_mm": distribution(mc, "max_error_swing_down_m", 1e3)},
            "failures": [r for r in mc if not r["success"]],
            "runs_detail": mc},
        "nominal": by_id["nominal"] if sweeps else None,
    }
    if sweeps:
        results["sweeps"] = {f: [by_id["nominal" if v == NOMINAL[f] else f"{f}={v:g}"]
                                 for v in sorted(vals)] for f, vals in sweeps.items()}
        results["breaking_points"] = breaking_points(sweeps, by_id)
    if not args.no_plot:
        args.results_dir.mkdir(parents=True, exist_ok=True)
        results["plots"] = [str(plot_mc(mc, args.results_dir / f"{NAME}_mc.png"))]
        if sweeps:
            results["plots"].append(str(plot_sweeps(sweeps, by_id,
                                                    args.results_dir / f"{NAME}_sweep.png")))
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
