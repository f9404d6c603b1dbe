"""How long the planner takes for a full up_hold_down (paper Fig. 3), target < 100 ms.

Prints the mean and the minimum over a few runs, after one warm-up run (which loads the
URDF into the planner's own pybullet client). Writes nothing.
"""

import time

from twokpi.core.model import load_robot_model
from twokpi.core.planner.maneuvers import plan

RUNS = 7
HOLD_TIME = 3.0


def main() -> None:
    """Print the figures."""
    model = load_robot_model()
    ref = plan("up_hold_down", hold_time=HOLD_TIME, model=model)
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        plan("up_hold_down", hold_time=HOLD_TIME, model=model)
        times.append(time.perf_counter() - start)
    print(f"plan up_hold_down (hold {HOLD_TIME} s, {len(ref)} samples every "
          f"{ref.sample_period} s): mean {1e3 * sum(times) / RUNS:.1f} ms, "
          f"min {1e3 * min(times):.1f} ms over {RUNS} runs")


if __name__ == "__main__":
    main()
