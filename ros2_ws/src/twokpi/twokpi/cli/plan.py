"""twokpi-plan: plan a manoeuvre (paper §4) and print its figures, without ROS.

    twokpi-plan swing_up [--radius R] [--hold-time S] [--sample-period DT] [--json] [--png PATH]

Bad input gives one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from twokpi.core.planner.maneuvers import DEFAULT_HOLD_TIME, DEFAULT_SAMPLE_PERIOD, plan
from twokpi.core.planner.validate import MANEUVERS, PlanError
from twokpi.core.reference import Reference

#: Interval between the pendulum segments S–H drawn in the figure (s).
FIGURE_PENDULUM_INTERVAL = 0.05


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + message
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="twokpi-plan", description=(
        "Plan a manoeuvre of the 2kpi robot (flatness planner, paper §4): H follows a "
        "circle of radius R in the x-z plane, the pendulum crossing free fall at t_c. "
        "Prints a summary (or JSON) and checks the plan against the robot's limits "
        "(joint speeds and torques from the URDF, 7 g at H)."),
        epilog="Exit codes: 0 plan ok, 2 bad input or a limit exceeded (reason on stderr).")
    p.add_argument("maneuver", choices=MANEUVERS, metavar="MANEUVER",
                   help=f"one of: {', '.join(MANEUVERS)}")
    p.add_argument("--radius", type=float, default=None, metavar="R",
                   help="radius of the circle of H in m (default: l_H of the robot); with "
                        "R != l_H the circle is centred at (R - l_H) on z, so that S still "
                        "hangs at O and stands upright at 2(R - l_H)")
    p.add_argument("--hold-time", type=float, default=DEFAULT_HOLD_TIME, metavar="S",
                   help="time held upright in up_hold_down, or still in hold_down/hold_up, "
                        f"in s (default {DEFAULT_HOLD_TIME})")
    p.add_argument("--sample-period", type=float, default=DEFAULT_SAMPLE_PERIOD, metavar="DT",
                   help=f"grid of the reference in s (default {DEFAULT_SAMPLE_PERIOD})")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--png", metavar="PATH",
                   help="write a figure of the paths of H and S in the x-z plane (like Fig. 2)")
    return p


def summary(ref: Reference) -> dict:
    """The figures of a plan: duration, s_c, t_c, radius, peaks vs limits (§4, §6.1)."""
    peak_tau = np.abs(ref.effort).max(axis=0)
    peak_qd = np.abs(ref.q_d1).max(axis=0)
    return {
        "maneuver": ref.maneuver,
        "duration": ref.duration,
        "swing_time": ref.metadata["swing_time"],
        "s_c": None if math.isnan(ref.s_c) else ref.s_c,
        "t_c": list(ref.t_c),
        "radius": ref.radius,
        "l_h": ref.l_h,
        "g": ref.g,
        "sample_period": ref.sample_period,
        "samples": len(ref),
        "peak_h_acceleration": ref.metadata["peak_h_acceleration"],
        "peak_h_acceleration_g": ref.metadata["peak_h_acceleration"] / ref.g,
        "peak_torques": dict(zip(ref.effort_joint_names, peak_tau.tolist())),
        "peak_joint_speeds": dict(zip(ref.joint_names, peak_qd.tolist())),
        "max_passive_torque": ref.metadata["max_passive_torque"],
    }


def _text(info: dict) -> str:
    s_c = "-" if info["s_c"] is None else f"{info['s_c']:.3f}"
    t_c = ", ".join(f"{x:.3f}" for x in info["t_c"]) or "-"
    torques = ", ".join(f"{k} {v:.2f}" for k, v in info["peak_torques"].items())
    speeds = ", ".join(f"{k} {v:.2f}" for k, v in info["peak_joint_speeds"].items())
    return "\n".join([
        f"{info['maneuver']}: {info['duration']:.3f} s ({info['samples']} samples every "
        f"{info['sample_period']} s), r = {info['radius']:.3f} m, swing T = "
        f"{info['swing_time']:.3f} s",
        f"s_c = {s_c}, t_c = {t_c} s",
        f"peak |A_H| = {info['peak_h_acceleration_g']:.2f} g",
        f"peak torques (N·m): {torques}",
        f"peak joint speeds (rad/s): {speeds}",
        f"max passive torque: {info['max_passive_torque']:.1e} N·m",
    ])


def write_figure(ref: Reference, path: str) -> None:
    """Paths of H and S in the x-z plane with the pendulum S–H at regular times (Fig. 2)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    step = max(1, round(FIGURE_PENDULUM_INTERVAL / ref.sample_period))
    for k in range(0, len(ref), step):
        ax.plot([ref.s[k, 0], ref.h[k, 0]], [ref.s[k, 2], ref.h[k, 2]], color="0.7", lw=0.8)
    ax.plot(ref.h[:, 0], ref.h[:, 2], label="H (oscillation centre)")
    ax.plot(ref.s[:, 0], ref.s[:, 2], label="S (suspension point)")
    for t_c in ref.t_c:
        k = round(t_c / ref.sample_period)
        ax.plot([ref.s[k, 0], ref.h[k, 0]], [ref.s[k, 2], ref.h[k, 2]], "r", lw=1.5)
    ax.plot([], [], "r", label="pendulum at t_c (free fall)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{ref.maneuver}, r = {ref.radius:.3f} m, T = {ref.metadata['swing_time']:.3f} s")
    ax.legend(loc="lower right", fontsize="small")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Entry point of `twokpi-plan`."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        ref = plan(args.maneuver, radius=args.radius, hold_time=args.hold_time,
                   sample_period=args.sample_period)
        info = summary(ref)
        if args.png:
            write_figure(ref, args.png)
    except PlanError as exc:
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    except OSError as exc:
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    print(json.dumps(info, indent=2) if args.json else _text(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
