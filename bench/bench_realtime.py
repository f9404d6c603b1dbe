"""Real-time budget: the graph (real-time simulator) holding upright.

The graph starts with the simulator in `realtime` mode (a thread paces the physics by
absolute wall-clock deadlines and whatever command has arrived is used), its nodes
grouped into processes as the YAML says (or --group / --no-groups); swing_up is
requested on /plan
like `twokpi-swing` does, and the pendulum is then watched upright for --hold seconds
(default 60). Measured over the hold:
- measurement period achieved (the simulator's own wall-clock figures, /diagnostics
  "timing": mean, p99 and max; jitter = period − 4 ms);
- control period achieved: intervals between the /joint_efforts commands as they
  reach the bench process (includes the bench process's own scheduling: an upper
  bound of the jitter the simulator sees);
- sensor-to-torque latency: wall time from the simulator publishing a control
  instant's measurement to applying the command stamped with it (p50, p99, max), for
  every command, the late ones included;
- missed control instants: commands that came after the next measurement;
- CPU of every node process (/proc/<pid>/stat), as a share of one core, its busiest
  threads, and the graph's CPU seconds per simulated second (the steady figure);
- the machine's steal and other work: the deadline goals only count in a run where
  both together stay under 0.05 cores, and the output says when a run does not count.
--fifo runs the node processes under real-time scheduling (SCHED_FIFO), to separate
what the nodes cost from what the other work on the machine does to them.
Goals (2-core machine): CPU ≤ 0.40 cores per simulated second (all nodes,
recorder off); measurement period 4 ms with p99 jitter ≤ 0.5 ms; ≤ 1 % of the control
instants missed; sensor-to-torque p99 ≤ 2 ms.
"""

from __future__ import annotations

import json

import benchlib

NAME = "realtime"
GOALS = {"cpu_per_sim_second": 0.40, "measurement_p99_jitter_s": 0.5e-3,
         "missed_fraction": 0.01, "latency_p99_s": 2e-3, "counts_below_cores": 0.05}


def _sim_values_at(run, t_ns: int) -> dict:
    """The simulator's /diagnostics first published at or after sim time t_ns."""
    for _, values in run.sim_history:
        if float(values.get("sim_time", 0.0)) * 1e9 >= t_ns:
            return values
    return run.sim_history[-1][1] if run.sim_history else {}


def main(argv=None) -> int:
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--hold", type=float, default=60.0, help="s upright after the swing-up")
    p.add_argument("--fifo", type=int, default=0, metavar="PRIORITY",
                   help="run the node processes under SCHED_FIFO at this priority (1-99; "
                        "needs root or CAP_SYS_NICE); default: normal scheduling")
    benchlib.add_graph_options(p)
    args = p.parse_args(argv)
    hold = 1.0 if args.smoke else args.hold
    from graphlib import period_stats, run_on_graph

    groups = benchlib.graph_groups(args)
    # A smoke run checks that the script works, not the machine's deadlines: it runs the
    # chain at twokpi-graph's realtime priority where allowed, so that a busy machine's
    # late command does not brake the drive and leave nothing to measure.
    fifo = args.fifo
    if args.smoke and not fifo:
        from twokpi_bringup.graph import chain_priority

        fifo = chain_priority(None, "realtime")
    run = run_on_graph("realtime", "swing_up", 0.0, hold, fifo_priority=fifo,
                       groups=groups, overrides=benchlib.graph_overrides(args))
    swing_end_ns = run.start_ns + int(round(run.outcome.get("duration", 0.0) * 1e9))
    in_hold = run.effort_stamp_ns >= swing_end_ns
    timing = run.sim_timing()
    start_timing, end_timing = (
        json.loads(v["timing"]) if "timing" in v else {}
        for v in (_sim_values_at(run, swing_end_ns), _sim_values_at(run, run.end_ns)))
    missed_total = int(timing.get("missed_control_instants", 0))
    missed_hold = int(end_timing.get("missed_control_instants", 0)) - \
        int(start_timing.get("missed_control_instants", 0))
    instants_hold = int(end_timing.get("control_instants", 0)) - \
        int(start_timing.get("control_instants", 0))
    meas = timing.get("measurement_period_s", {})
    lat = timing.get("latency_s", {})
    nominal_meas, nominal_ctrl = 0.004, 0.012
    missed_fraction = missed_hold / instants_hold if instants_hold else None
    counts = benchlib.deadline_run_counts(run.machine, GOALS["counts_below_cores"])
    cpu_sim = run.cpu_per_sim_second()
    results = {
        "hold_s": hold, "success": bool(run.outcome.get("success")),
        "process_groups": [list(g) for g in groups] if groups is not None else "yaml",
        "overrides": args.set,
        "processes": sorted(run.cpu), "cpu_per_sim_second": cpu_sim,
        "deadline_run_counts": counts,
        "scheduling": f"SCHED_FIFO {fifo}" if fifo else "normal (SCHED_OTHER)",
        "max_angle_from_up_in_hold_deg": run.outcome.get("max_angle_from_up_in_hold_deg"),
        "sim_per_wall": run.sim_rate(swing_end_ns, run.end_ns),
        "measurement_period_s": {
            **meas, "nominal": nominal_meas,
            "p99_jitter": (meas["p99"] - nominal_meas) if meas.get("n") else None,
            "max_jitter": (meas["max"] - nominal_meas) if meas.get("n") else None,
            "window": "the simulator's last 15000 periods (60 s)"},
        "control_period_s": {**period_stats(run.effort_wall[in_hold], nominal_ctrl),
                             "nominal": nominal_ctrl,
                             "seen_by": "the bench process (arrival of /joint_efforts)"},
        "latency_s": {**lat, "window": "the simulator's last 15000 control instants"},
        "missed_control_instants": {"in_hold": missed_hold, "hold_instants": instants_hold,
                                    "fraction_in_hold": missed_fraction,
                                    "total": missed_total,
                                    "late_commands": timing.get("late_commands"),
                                    "never_commanded": timing.get("never_commanded"),
                                    "control_instants": timing.get("control_instants"),
                                    "hold_window": "simulator diagnostics (1 Hz) at the "
                                                   "end of the swing-up and of the hold"},
        "cpu_share": run.cpu, "cpu_share_total": sum(run.cpu.values()),
        "cpu_share_by_thread": run.threads,
        "cpu_share_bench_process": run.cpu_bench, "machine_during_run": run.machine,
        "goals": GOALS, "exit_codes": run.exit_codes,
    }
    results["goals_met"] = {
        "cpu_per_sim_second": bool(cpu_sim <= GOALS["cpu_per_sim_second"]),
        "measurement_p99_jitter": bool(results["measurement_period_s"]["p99_jitter"] is not None
                                       and results["measurement_period_s"]["p99_jitter"]
                                       <= GOALS["measurement_p99_jitter_s"]),
        "missed_fraction": bool(missed_fraction is not None
                                and missed_fraction <= GOALS["missed_fraction"]),
        "latency_p99": bool(lat.get("n") and lat["p99"] <= GOALS["latency_p99_s"]),
    }
    path = benchlib.write_results(NAME, args, results)
    ms = lambda x: f"{1e3 * x:.3f}" if x is not None else "-"  # noqa: E731
    cp = results["control_period_s"]
    print(f"real-time graph: swing_up then {hold:g} s upright "
          f"({'held' if results['success'] else 'NOT held'}, "
          f"max {results['max_angle_from_up_in_hold_deg'] or float('nan'):.2f}° from up)")
    print(benchlib.table(("period (ms)", "nominal", "mean", "p99 jitter", "max jitter", "goal"), [
        ("measurement (simulator)", "4", ms(meas.get("mean")),
         ms(results["measurement_period_s"]["p99_jitter"]),
         ms(results["measurement_period_s"]["max_jitter"]), "p99 jitter < 0.5"),
        ("control (at the bench)", "12", ms(cp.get("mean")), ms(cp.get("p99_jitter")),
         ms(cp.get("max_jitter")), "none missed"),
    ]))
    print(benchlib.table(("latency (ms)", "mean", "p50", "p99", "max", "goal"), [
        ("sensor-to-torque", ms(lat.get("mean")), ms(lat.get("p50")), ms(lat.get("p99")),
         ms(lat.get("max")), "p99 < 2")]))
    print(f"missed control instants in the hold: {missed_hold} of {instants_hold} "
          f"({100 * (missed_fraction or 0.0):.2f} %, goal ≤ 1 %; since the start "
          f"{missed_total} of {timing.get('control_instants')}, "
          f"{timing.get('late_commands')} of them timed late)")
    benchlib.print_graph_cpu(run)
    print(f"graph CPU per simulated second: {cpu_sim:.3f} cores (goal ≤ 0.40)")
    benchlib.print_machine_load(results["machine_during_run"])
    benchlib.print_deadline_verdict(counts, results["goals_met"], GOALS["counts_below_cores"])
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
