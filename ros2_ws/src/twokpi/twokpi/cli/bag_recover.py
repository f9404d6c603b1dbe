"""twokpi-bag-recover: make a bag whose recorder was killed readable again.

    twokpi-bag-recover BAG [-o OUT]

Reads every complete chunk of the damaged .mcap and writes a complete bag (summary,
rosbag2 metadata, metadata.yaml): in place by default (the damaged file is kept as
<file>.damaged), or into a new folder OUT.
"""

from __future__ import annotations

import sys

from twokpi.bag.errors import BagError
from twokpi.bag.recover import recover
from twokpi.cli.bag_common import OneLineParser, fail, print_counts

PROG = "twokpi-bag-recover"


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog=PROG, description=(
        "Recover an MCAP bag without summary (recorder killed): keeps every complete chunk."))
    p.add_argument("bag", help="bag folder or its .mcap file")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="write the recovered bag to this new folder instead of in place")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        report = recover(args.bag, args.output)
    except (BagError, OSError) as exc:
        return fail(PROG, exc)
    if not report.written:
        print(f"{PROG}: {report.source}: {report.reason}")
        return 0
    print(f"{PROG}: {report.message_count} messages from {report.chunks} chunks of "
          f"{report.source} (stopped at byte {report.stopped_at}: {report.reason})")
    print(f"{PROG}: wrote {report.output}" + (
        f"; damaged file kept as {report.backup}" if report.backup else ""))
    print_counts(report.counts)
    return 0
