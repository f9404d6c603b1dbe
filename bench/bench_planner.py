"""How long the planner takes for a full up_hold_down (paper Fig. 3), target < 100 ms.

The mean and the minimum over a few runs, after one warm-up run (which loads the URDF
into the planner's own pybullet client).
"""

import time

import benchlib
from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan

NAME = "planner"
RUNS = 7
HOLD_TIME = 3.0
GOAL_S = 0.100


def main(argv=None) -> int:
    args = benchlib.parser(NAME, __doc__.split("\n")[0]).parse_args(argv)
    runs = 2 if args.smoke else RUNS
    model = load_robot_model()
    ref = plan("up_hold_down", hold_time=HOLD_TIME, model=model)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        plan("up_hold_down", hold_time=HOLD_TIME, model=model)
        times.append(time.perf_counter() - start)
    results = {"maneuver": "up_hold_down", "hold_time_s": HOLD_TIME, "samples": len(ref),
               "sample_period_s": ref.sample_period, "runs": runs,
               "mean_s": sum(times) / runs, "min_s": min(times), "goal_s": GOAL_S,
               "goal_met": sum(times) / runs < GOAL_S}
    path = benchlib.write_results(NAME, args, results)
    print(f"plan up_hold_down (hold {HOLD_TIME:g} s, {len(ref)} samples every "
          f"{ref.sample_period} s): mean {1e3 * results['mean_s']:.1f} ms, "
          f"min {1e3 * results['min_s']:.1f} ms over {runs} runs (goal < 100 ms)")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
