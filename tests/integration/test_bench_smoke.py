"""The benchmarks' --smoke versions still run and write the JSON they promise.

Each bench/ script runs as a child process (as `make bench` runs it), in this test
run's ROS domain, with its results in a temporary directory; the figures of a smoke
run mean nothing, only their presence and sanity are checked. About a minute in all.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from twokpi.nodes.runner import ended_cleanly

BENCH = Path(__file__).resolve().parents[2] / "bench"
NODES = {"sim", "derivator", "pendulum_controller", "joint_controller", "planner"}


def run_bench(name: str, tmp_path: Path, env: dict, timeout: float = 240.0) -> dict:
    out = tmp_path / "results"
    proc = subprocess.run([sys.executable, str(BENCH / f"bench_{name}.py"), "--smoke",
                           "--results-dir", str(out)], env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    doc = json.loads((out / f"{name}.json").read_text())
    assert doc["benchmark"] == name and doc["smoke"] is True
    assert doc["machine"]["nproc"] >= 1 and doc["machine"]["cpu_model"]
    assert "--smoke" in doc["command"]
    assert str(out) in proc.stdout  # the table ends with where the JSON went
    return doc["results"]


def finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def positive(x) -> bool:
    """A speed figure that was measured: how fast depends on the machine's load (a third
    worker beside the harness gave 0.47 of real time), so it is not judged."""
    return finite(x) and x > 0


def test_help_of_every_benchmark():
    for script in sorted(BENCH.glob("bench_*.py")) + [BENCH / "run_all.py"]:
        proc = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 0, (script, proc.stderr)
        assert "--smoke" in proc.stdout, script


def test_derivator(tmp_path, ros_env):
    r = run_bench("derivator", tmp_path, ros_env)
    assert set(r["series"]) == {"constant", "varying ±50 % at 1 Hz"}
    for rows in r["series"].values():
        for row in rows:
            assert row["finite_difference_rms_rad_s"] > 0.0
            assert 0.0 <= row["derivator_rms_rad_s"] < row["finite_difference_rms_rad_s"]
    assert r["min_ratio_at_or_below_0.01_rad_s"] > 1.0
    assert Path(r["plot"]).stat().st_size > 1000


def test_planner(tmp_path, ros_env):
    r = run_bench("planner", tmp_path, ros_env)
    assert 0.0 < r["min_s"] <= r["mean_s"] and finite(r["mean_s"])
    assert r["samples"] > 1000


def test_plant(tmp_path, ros_env):
    r = run_bench("plant", tmp_path, ros_env)
    assert positive(r["raw_pybullet_sim_per_wall"])
    assert all(positive(v) for v in r["plant_sim_per_wall"].values())


def test_robustness(tmp_path, ros_env):
    r = run_bench("robustness", tmp_path, ros_env)
    mc = r["monte_carlo"]
    assert mc["runs"] == 4 and 0.0 <= mc["success_rate"] <= 1.0
    assert len(mc["runs_detail"]) == 4 and all(len(x["mass_links"]) == 3
                                               for x in mc["runs_detail"])
    assert r["nominal"]["success"], r["nominal"]
    assert set(r["breaking_points"]) == {"mass", "inertia", "friction", "noise_counts",
                                         "latency_ms", "tilt_deg"}
    assert all(Path(p).stat().st_size > 1000 for p in r["plots"])


def test_robustness_repeats_with_its_seed(tmp_path, ros_env):
    """Fixed seed, same figures: the Monte-Carlo part twice, without sweeps or plots."""
    runs = []
    for i in range(2):
        out = tmp_path / f"r{i}"
        subprocess.run([sys.executable, str(BENCH / "bench_robustness.py"), "--smoke",
                        "--no-sweep", "--no-plot", "--results-dir", str(out)], env=ros_env,
                       check=True, capture_output=True, timeout=120)
        detail = json.loads((out / "robustness.json").read_text())["results"]["monte_carlo"]
        runs.append([(d["id"], d["max_angle_hold_deg"], d["final_angle_from_hanging_deg"])
                     for d in detail["runs_detail"]])
    assert runs[0] == runs[1]


def test_sweep(tmp_path, ros_env):
    r = run_bench("sweep", tmp_path, ros_env)
    assert [row["workers"] for row in r["by_workers"]] == [1, 2]
    assert all(row["runs"] == 4 and row["runs_per_minute"] > 0 for row in r["by_workers"])
    assert r["identical_figures"] is True


@pytest.mark.ros
def test_tracking(tmp_path, ros_env):
    r = run_bench("tracking", tmp_path, ros_env)
    swing = r["harness"]["swing_up"]
    assert 1e-3 < swing["phases"]["swing_up"]["position_error_m"]["max"] < 0.1
    assert swing["upright_angle"]["hold_up"]["max_deg"] < 5.0
    assert all(0.0 < f < 1.0 for f in swing["limits"]["peak_torque_fraction"])
    assert swing["spread"]
    g = r["graph"]
    assert 0 < g["ground_truth_samples"] <= g["control_instants"]
    # from the ground truth the bench heard: under load it hears the first instants late
    # (0.65 mm once, from the end of the swing-up only), so only its range is checked
    assert 0.0 < g["phases"]["swing_up"]["position_error_m"]["max"] < 0.1


@pytest.mark.ros
def test_sim_node(tmp_path, ros_env):
    r = run_bench("sim_node", tmp_path, ros_env)
    assert positive(r["sim_node_lockstep_real_time_factor"])


@pytest.mark.ros
def test_lockstep(tmp_path, ros_env):
    r = run_bench("lockstep", tmp_path, ros_env)
    assert positive(r["harness"]["sim_per_wall"]) and r["harness"]["success"]
    g = r["graph"]
    assert positive(g["sim_per_wall"])
    assert g["success"], g
    assert set(g["cpu_share"]) == NODES
    assert g["cpu_per_sim_second"] > 0 and r["graph_over_harness"] > 0
    assert all(ended_cleanly(v) for v in g["exit_codes"].values()), g["exit_codes"]
    assert all(v > 0 for v in r["module_us_per_call"].values())


@pytest.mark.ros
@pytest.mark.realtime  # its chain at SCHED_FIFO: make test runs it with the realtime tests
def test_realtime(tmp_path, ros_env):
    r = run_bench("realtime", tmp_path, ros_env)
    meas = r["measurement_period_s"]
    assert meas["n"] > 100 and 0.003 < meas["mean"] < 0.008  # a loaded machine lags
    # every control instant is either on time (its command came before the next
    # measurement) or counted as missed; every command is timed, the late ones too; how
    # many of each depends on the machine's load
    missed = r["missed_control_instants"]
    assert missed["control_instants"] > 10
    on_time = r["latency_s"]["n"] - missed["late_commands"]
    assert abs(on_time + missed["total"] - missed["control_instants"]) <= 1
    assert missed["late_commands"] + missed["never_commanded"] <= missed["total"]
    assert 0 <= missed["in_hold"] <= missed["total"]
    assert r["control_period_s"]["n"] > 10
    assert set(r["cpu_share"]) == NODES
    assert r["cpu_per_sim_second"] > 0
    assert isinstance(r["deadline_run_counts"], bool)
    assert set(r["goals_met"]) == {"cpu_per_sim_second", "measurement_p99_jitter",
                                   "missed_fraction", "latency_p99"}


@pytest.mark.realtime  # likewise
def test_view(tmp_path, ros_env):
    r = run_bench("view", tmp_path, ros_env, timeout=400.0)
    assert set(r) == {"no view", "view, no client", "view and clients"}
    for case in r.values():
        assert case["missed_after_start"] >= 0 and case["missed_in_phase"] >= 0
        assert case["after_start_s"] > 0 and case["phase_s"] > 0
        assert isinstance(case["drive_fault"], str)


# -- the harness and plant options the benchmarks rely on ---------------------------------
def test_harness_command_latency_delays_each_torque_by_its_latency():
    import numpy as np
    from twokpi.core.planner.maneuvers import plan
    from twokpi.harness.closed_loop import run_maneuver

    ref = plan("swing_up")
    now = run_maneuver(ref, t_after=0.2)
    zero = run_maneuver(ref, t_after=0.2, command_latency=0.0)
    np.testing.assert_array_equal(now.h, zero.h)
    late = run_maneuver(ref, t_after=0.2, command_latency=0.004)
    # 4 ms < one 12 ms period: at each control instant the previous command is in force
    np.testing.assert_array_equal(late.extra["torque"][1:], late.extra["torque_command"][:-1])
    assert not np.array_equal(late.h, now.h)


def test_plant_mass_and_inertia_per_link():
    import numpy as np
    from twokpi.core.model import load_robot_model
    from twokpi.sim.plant import PybulletPlant

    model = load_robot_model()

    def fall(**kw):
        with PybulletPlant(model, initial_phi=(0.3, 0.1), **kw) as plant:
            plant.advance(300)
            return plant.true_state()[0]

    np.testing.assert_array_equal(fall(mass_scale=[1.2] * 3, inertia_scale=[0.8] * 3),
                                  fall(mass_scale=1.2, inertia_scale=0.8))
    assert not np.array_equal(fall(mass_scale=[1.0, 1.0, 1.5]), fall())
    with pytest.raises(ValueError):
        PybulletPlant(model, mass_scale=[1.0, 1.0])
