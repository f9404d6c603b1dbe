"""What the bag commands share: one-line errors and the exit code for user mistakes."""

from __future__ import annotations

import argparse
import sys

#: Exit code of a user mistake (bad argument, missing or damaged bag).
USAGE_ERROR = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, not usage + message."""

    def error(self, message: str) -> None:
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message}\n")


def fail(prog: str, message: object) -> int:
    """Print a user-facing error and return the exit code for it."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    return USAGE_ERROR


def print_counts(counts: dict[str, int], stream=sys.stdout) -> None:
    """A per-topic table of message counts, with the total."""
    width = max([len(t) for t in counts] + [5])
    for topic, count in sorted(counts.items()):
        print(f"  {topic:<{width}}  {count:>9}", file=stream)
    print(f"  {'total':<{width}}  {sum(counts.values()):>9}", file=stream)
