"""Entry point of the control chain's containers: twokpi-graph's real-time priority rule.

    python3 chain.py COMMAND...      (compose: the entrypoint of sim, derivator and both
                                      controllers; started as root, see below)

The priority is `twokpi_bringup.graph.chain_priority`, as twokpi-graph decides it for
the same nodes: TWOKPI_FIFO (like --fifo: 1-98, 0 for normal scheduling) if set,
checked; else 10 in realtime mode (TWOKPI_SIM_MODE) where the system allows it, with
a warning where it does not, and 0 in lockstep. The node is then told by
TWOKPI_FIFO_PRIORITY, and applies it itself once built (nodes/realtime.py).

The container starts as root only because a non-root process gets no capability from
Docker's `cap_add`: this drops to TWOKPI_UID:TWOKPI_GID (default 1000:1000, the image's
user twokpi; the whole graph runs as one user, docker/compose.yaml says why) with
setpriv, keeping CAP_SYS_NICE (as an ambient capability) when the node needs it, and
nothing otherwise.
"""

import os
import sys

from twokpi.nodes.realtime import FIFO_ENV, fifo_priority
from twokpi_bringup.graph import chain_priority


def main(argv: list[str]) -> int:
    if not argv:
        print("chain.py: usage: chain.py COMMAND...", file=sys.stderr)
        return 2
    asked = os.environ.get("TWOKPI_FIFO", "")
    try:
        priority = chain_priority(fifo_priority(asked) if asked else None,
                                  os.environ.get("TWOKPI_SIM_MODE", "lockstep"))
    except (ValueError, PermissionError) as err:
        print(f"chain.py: TWOKPI_FIFO={asked}: {err}", file=sys.stderr)
        return 2
    os.environ.pop(FIFO_ENV, None)
    caps = ["--inh-caps=-all"]
    if priority:
        os.environ[FIFO_ENV] = str(priority)
        caps = ["--inh-caps=-all,+sys_nice", "--ambient-caps=+sys_nice"]
    uid, gid = os.environ.get("TWOKPI_UID", "1000"), os.environ.get("TWOKPI_GID", "1000")
    os.execvp("setpriv", ["setpriv", f"--reuid={uid}", f"--regid={gid}", "--clear-groups",
                          *caps, "--", *argv])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
