"""One sweep case on the harness: up_hold_down (paper Fig. 3) against the pybullet
plant (harness.closed_loop.run_maneuver), judged by the one judge of every run
(analysis.outcome.judge, through ManeuverLog.summary): within 2° of upright for the
whole hold, and of hanging at the end, the run having reached its end. The
figures are plain JSON values and depend only on the case's parameters and the plan:
the same case gives the same figures on any worker.
"""

from __future__ import annotations

import functools
import math
import time

from twokpi.core.model import load_robot_model
from twokpi.core.reference import Reference

MANEUVER = "up_hold_down"
#: What a case's figures hold (and "error" when the harness raised).
FIGURES = ("success", "completed", "max_angle_hold_deg", "final_angle_from_hanging_deg",
           "max_error_swing_up_m", "max_error_hold_m", "max_error_swing_down_m")


def plan_reference(hold: float) -> Reference:
    """The plan every case of this hold time runs (computed once per sweep)."""
    from twokpi.core.planner.maneuvers import plan

    return plan(MANEUVER, hold_time=hold)


@functools.lru_cache(maxsize=1)
def _model():
    return load_robot_model()  # once per worker process, not per case


def prepare() -> None:
    """What a worker needs before its first case: the harness imported (pybullet first,
    without its build-time line) and the robot model loaded."""
    from twokpi.sim.quiet_pybullet import import_pybullet

    import_pybullet()
    from twokpi.harness import closed_loop  # noqa: F401

    _model()


def run_case(params: dict, reference: Reference) -> dict:
    """{"figures": {...}, "wall_s": s} of one closed-loop run of `params` on `reference`
    (planned with params["hold"]). A case the harness refuses (it raised) is a failed
    case whose figures say why, so that one bad corner does not stop a long sweep."""
    prepare()
    from twokpi.harness.closed_loop import run_maneuver

    model = _model()
    count = float(model.encoder_resolution[0])  # one count of the arm encoders, rad
    tilt = math.radians(params["tilt_deg"])
    azimuth = params["tilt_azimuth"]
    start = time.perf_counter()
    try:
        log = run_maneuver(
            reference, model=model,
            initial_tilt=(tilt * math.cos(azimuth), tilt * math.sin(azimuth)),
            command_latency=params["latency_ms"] / 1e3, t_after=params["t_after"],
            tau=(params["sigma1"], params["sigma2"], params["sigma3"]),
            loop_tau=params["loop_tau"], velocity_loop=params["velocity_loop"],
            pendulum_law=params["pendulum_law"],
            plant_kwargs={"mass_scale": params.get("mass_links", params["mass"]),
                          "inertia_scale": params.get("inertia_links", params["inertia"]),
                          "joint_friction": params["friction"],
                          "encoder_noise": params["noise_counts"] * count,
                          "seed": params["seed"]})
    except Exception as exc:  # noqa: BLE001 (reported in the figures and the summary)
        nan = float("nan")
        figures = {k: nan for k in FIGURES} | {"success": False, "completed": False,
                                               "error": f"{type(exc).__name__}: {exc}"}
        return {"figures": figures, "wall_s": time.perf_counter() - start}
    # a lost run stops its log early: it should reach the end of the rest after the plan
    s = log.summary(until=reference.duration + params["t_after"] - 0.05)
    nan = float("nan")
    errors = s["max_position_error"]
    figures = {"success": s["success"], "completed": s["completed"],
               "max_angle_hold_deg": s.get("max_angle_from_up_in_hold_deg", nan),
               "final_angle_from_hanging_deg": s["final_angle_from_down_deg"],
               "max_error_swing_up_m": errors.get("swing_up", nan),
               "max_error_hold_m": errors.get("hold_up", nan),
               "max_error_swing_down_m": errors.get("swing_down", nan)}
    return {"figures": figures, "wall_s": time.perf_counter() - start}
