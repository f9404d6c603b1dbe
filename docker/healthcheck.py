"""The image's HEALTHCHECK: is the container's twokpi node process alive?

    python3 healthcheck.py [PREFIX]      (PREFIX defaults to "twokpi-")

Exit 0 if some process runs a console script whose name starts with PREFIX and is not a
zombie, stopped or dead; exit 1 otherwise. It reads /proc only: no DDS participant, no
site-packages (the image runs it with `python3 -S`): a few tens of ms.

Only argv[0] and argv[1] are looked at: a console script runs as
`<venv>/bin/python <venv>/bin/twokpi-sim ...` (its shebang), and argv[0] covers a direct
exec. Later arguments are ignored on purpose: docker-init (compose `init: true`) runs as
`docker-init -- twokpi-sim ...` and must not count as the node, and matching the whole
command line (`pgrep -f twokpi-`) would also match a shell that runs the check itself.

Standard library only, so that it works with any Python 3 in the image.
"""

import os
import sys
from pathlib import Path

DEAD_STATES = {"Z", "T", "t", "X", "x"}  # zombie, stopped, traced-stop, dead


def live_processes(prefix: str, proc: Path = Path("/proc")) -> list[tuple[int, str]]:
    """(pid, script name) of every live process running a `prefix*` script."""
    found = []
    for entry in proc.iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")[:2]
            stat = (entry / "stat").read_text()
        except OSError:  # exited while we looked, or not ours to read
            continue
        names = [os.path.basename(a.decode(errors="replace")) for a in argv if a]
        script = next((n for n in names if n.startswith(prefix)), None)
        state = stat.rpartition(")")[2].split()[:1]
        if script and state and state[0] not in DEAD_STATES:
            found.append((int(entry.name), script))
    return found


def main(argv: list[str]) -> int:
    prefix = argv[1] if len(argv) > 1 else "twokpi-"
    alive = live_processes(prefix)
    if not alive:
        print(f"unhealthy: no live process running a {prefix}* script")
        return 1
    print("alive: " + ", ".join(f"{name} (pid {pid})" for pid, name in alive))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
