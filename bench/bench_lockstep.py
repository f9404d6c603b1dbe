"""Lockstep speed: simulated seconds per wall second of up_hold_down (paper Fig. 3).

Three ways of running the same controllers against the same pybullet plant, in one run:
- graph: the nodes in their processes (twokpi_bringup.graph.Graph, lockstep
  simulator; grouped as the YAML says, or --group / --no-groups), up_hold_down
  requested on /plan like `twokpi-swing` does; the rate is taken from the stamps (sim
  time) and arrival times (wall) of /joint_efforts between the start of the manoeuvre
  and the end of its settling time; CPU per process (and its busiest threads) from
  /proc over the same span, and CPU seconds per simulated second;
- in-process graph: the same nodes in one process on one executor, the nodes
  scripts' own (EventsExecutor unless TWOKPI_EXECUTOR=single; not with --smoke);
- harness: the pure modules in one process, no ROS (harness.closed_loop.run_maneuver);
- the pure modules' cost per call (µs, best of 5 rounds): what each node spends on the
  mathematics, to
  set beside the graph's per-cycle budget (a 12 ms control period holds 3
  measurements; at 2x real time the whole chain has 6 ms for them).
Goals: the graph at ≥ 0.45 of the harness's speed measured in the same run,
and ≥ 3x real time on a quiet machine.
"""

from __future__ import annotations

import time

import benchlib
import numpy as np

NAME = "lockstep"


def harness_rate(maneuver: str, hold_time: float) -> dict:
    from twokpi.core.planner.maneuvers import plan
    from twokpi.harness.closed_loop import run_maneuver

    ref = plan(maneuver, hold_time=hold_time)
    start = time.perf_counter()
    log = run_maneuver(ref)
    wall = time.perf_counter() - start
    sim = float(log.t[-1] - log.t[0])
    return {"sim_s": sim, "wall_s": wall, "sim_per_wall": sim / wall,
            "success": log.summary()["success"]}


def inprocess_rate(maneuver: str, hold_time: float, settle: float) -> dict:
    """The same nodes in one process on one executor (twokpi.nodes.inprocess): DDS
    between the nodes still, but no process boundary and a single thread."""
    from twokpi.nodes.runner import make_executor

    benchlib.ros_environment()
    import rclpy
    from twokpi.nodes.inprocess import build_graph
    from twokpi.nodes.swing_client import SwingClient

    context = rclpy.context.Context()
    rclpy.init(context=context)
    graph = build_graph(context, executor=make_executor(context))
    client = SwingClient(context=context, settle_time=settle)
    graph.executor.add_node(client)
    sim = graph.nodes["sim"]
    try:
        spin = graph.executor.spin_once
        deadline = time.monotonic() + 300.0
        while not client.client.service_is_ready() and time.monotonic() < deadline:
            spin(timeout_sec=0.1)
        if not client.wait_listening(spin, 60.0):
            raise RuntimeError("the graph published nothing")
        client.request(maneuver, 0.0, hold_time, 0.0)
        while client.response is None and time.monotonic() < deadline:
            spin(timeout_sec=0.1)
        t0, sim0, cpu0 = time.monotonic(), sim.t_ns, time.process_time()
        while not client.done and time.monotonic() < deadline:
            spin(timeout_sec=0.1)
        wall = time.monotonic() - t0
        out = {"sim_per_wall": (sim.t_ns - sim0) / 1e9 / wall, "wall_s": wall,
               "cpu_share": (time.process_time() - cpu0) / wall,
               "success": bool(client.summary().get("success"))}
    finally:
        graph.executor.remove_node(client)
        client.destroy_node()
        graph.close()
        context.try_shutdown()
    return out


def module_costs(repeat: int) -> dict:
    """µs per call of the per-measurement and per-control-instant mathematics."""
    from twokpi.core.derivator import Derivator
    from twokpi.core.high_level_loop import PendulumLoop
    from twokpi.core.joint_control import held_reference_effort
    from twokpi.core.kinematics import pendulum_state
    from twokpi.core.model import load_robot_model
    from twokpi.core.planner.maneuvers import plan
    from twokpi.sim.plant import PybulletPlant

    model = load_robot_model()
    ref = plan("swing_up")
    sample = ref.sample(0.5)
    q5 = np.array([0.1, 0.3, -0.4, 0.2, 0.1])
    qd5 = np.array([0.5, -0.3, 0.2, 1.0, 0.4])
    loop = PendulumLoop(model)
    derivator = Derivator(model.encoder_resolution, clock=model.transition_clock)
    plant = PybulletPlant(model, initial_phi=(1.0, 0.3))
    plant.set_torques([0.0, 1.0, 0.5])
    plant.advance(100)

    readings = []
    for _ in range(repeat):
        plant.advance(4)
        r = plant.encoders()
        readings.append((plant.time, r.counts, r.last_transition, r.last_direction))
    cursor = iter(())

    def derive():
        nonlocal cursor
        reading = next(cursor, None)
        if reading is None:  # start over with a fresh derivator
            cursor = iter(readings)
            derivator.reset()
            reading = next(cursor)
        derivator.update(*reading)

    def per_call(fn, n=repeat, rounds=5):
        # the best of a few rounds: the machine may be shared
        fn()
        best = float("inf")
        for _ in range(rounds):
            t = time.perf_counter()
            for _ in range(n):
                fn()
            best = min(best, (time.perf_counter() - t) / n * 1e6)
        return best

    try:
        step = per_call(plant.step, 4 * repeat)
        out = {
            "plant_step_with_encoders": step,
            "derivator_update": per_call(derive),
            "pendulum_state": per_call(lambda: pendulum_state(model, q5, qd5)),
            "reference_sample": per_call(lambda: ref.sample(0.5)),
            "pendulum_loop_update": per_call(lambda: loop.update(q5, qd5, sample)),
            "pendulum_loop_joint_setpoint": per_call(
                lambda: loop.joint_setpoint(q5, np.array([0.1, 0.0, 0.2]), sample)),
            "held_reference_effort": per_call(lambda: held_reference_effort(ref, 0.5, 0.012)),
        }
    finally:
        plant.close()
    return out


def main(argv=None) -> int:
    p = benchlib.parser(NAME, __doc__.split("\n")[0])
    p.add_argument("--hold-time", type=float, default=3.0, help="s upright (default 3)")
    p.add_argument("--no-graph", action="store_true", help="skip the multi-process graph")
    p.add_argument("--no-inprocess", action="store_true", help="skip the in-process graph")
    benchlib.add_graph_options(p)
    args = p.parse_args(argv)
    groups = benchlib.graph_groups(args)
    maneuver, hold = ("swing_up", 0.0) if args.smoke else ("up_hold_down", args.hold_time)
    settle = 0.3 if args.smoke else 1.0
    results: dict = {"maneuver": maneuver, "hold_time": hold,
                     "goals": {"graph_over_harness": 0.45, "graph_sim_per_wall_quiet": 3.0},
                     "process_groups": [list(g) for g in groups] if groups is not None
                     else "yaml", "overrides": args.set}
    results["module_us_per_call"] = module_costs(50 if args.smoke else 500)
    results["harness"] = harness_rate(maneuver, hold)
    if not args.no_graph and not args.smoke and not args.no_inprocess:
        results["inprocess"] = inprocess_rate(maneuver, hold, settle)
    if not args.no_graph:
        from graphlib import run_on_graph

        run = run_on_graph("lockstep", maneuver, hold, settle, groups=groups,
                           overrides=benchlib.graph_overrides(args))
        timing = run.sim_timing()
        results["graph"] = {
            "sim_per_wall": run.sim_rate(), "wall_s": run.wall_s,
            "sim_s": (run.end_ns - run.start_ns) / 1e9, "startup_s": run.startup_s,
            "success": bool(run.outcome.get("success")), "outcome": run.outcome,
            "cpu_share": run.cpu, "cpu_share_total": sum(run.cpu.values()),
            "cpu_share_by_thread": run.threads, "cpu_per_sim_second": run.cpu_per_sim_second(),
            "cpu_share_bench_process": run.cpu_bench, "machine_during_run": run.machine,
            "latency_s": timing.get("latency_s", {}),
            "lockstep_timeouts": int(run.diagnostics.get("sim", {}).get("lockstep_timeouts", -1)),
            "exit_codes": run.exit_codes}
        results["graph_over_harness"] = (results["graph"]["sim_per_wall"]
                                         / results["harness"]["sim_per_wall"])
    path = benchlib.write_results(NAME, args, results)
    rows = [("harness (one process, no ROS)", results["harness"]["sim_per_wall"],
             results["harness"]["success"])]
    if "inprocess" in results:
        rows.insert(0, ("in-process graph (one executor)", results["inprocess"]["sim_per_wall"],
                        results["inprocess"]["success"]))
    if "graph" in results:
        g = results["graph"]
        label = ("a process per node" if len(g["cpu_share"]) == 5
                 else f"{len(g['cpu_share'])} processes")
        rows.insert(0, (f"graph ({label})", g["sim_per_wall"], g["success"]))
    print(f"lockstep speed, {maneuver}" + (f" (hold {hold:g} s)" if hold else ""))
    print(benchlib.table(("run", "sim s / wall s", "success"), rows))
    if "graph" in results:
        g = results["graph"]
        benchlib.print_graph_cpu(run)
        print(f"graph / harness speed in this run: {results['graph_over_harness']:.2f} "
              f"(goal ≥ 0.45); graph {g['sim_per_wall']:.2f}x real time (goal ≥ 3 on a "
              f"quiet machine); CPU per simulated second {g['cpu_per_sim_second']:.3f} cores")
        lat = g["latency_s"]
        if lat.get("n"):
            print(f"sensor-to-torque latency (wall): p50 {lat['p50'] * 1e3:.2f} ms, "
                  f"p99 {lat['p99'] * 1e3:.2f} ms")
    print(benchlib.table(("module", "µs per call"),
                         sorted(results["module_us_per_call"].items())))
    benchlib.print_machine_load(results.get("graph", {}).get("machine_during_run"))
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
