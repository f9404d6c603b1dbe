"""twokpi-plot: the control engineer's figures of a recorded run, as PNG files.

    twokpi-plot BAG [--out DIR]

Writes fig3_vh_angle.png, tracking_errors.png, joint_velocities.png and
joint_torques.png beside the bag (or into DIR). Needs no ROS and no built interfaces:
messages are decoded from the definitions stored in the bag.
"""

from __future__ import annotations

import sys

from twokpi.bag.errors import BagError
from twokpi.cli.bag_common import OneLineParser, fail

PROG = "twokpi-plot"


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog=PROG, description=(
        "Plot V_H against its reference and the pendulum angle (paper Fig. 3), the tracking "
        "errors of H, joint velocities against set-points and torques against limits."))
    p.add_argument("bag", help="bag folder or .mcap file")
    p.add_argument("--out", metavar="DIR", help="folder for the PNG files (default: the bag's)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    # Imported here so that --help answers without loading matplotlib.
    from twokpi.bag.plot import plot_figures

    try:
        written, skipped = plot_figures(args.bag, args.out)
    except (BagError, OSError) as exc:
        return fail(PROG, exc)
    for path in written:
        print(f"{PROG}: wrote {path}")
    for reason in skipped:
        print(f"{PROG}: skipped {reason}")
    return 0 if written else fail(PROG, "no figure could be drawn from this bag")
