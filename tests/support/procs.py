"""The node processes a graph script (twokpi-graph, twokpi-demo) started, by name, and
a process's scheduling state."""

from __future__ import annotations

from pathlib import Path


def child_pid(parent_pid: int, executable: str) -> int:
    """The pid of the child of `parent_pid` running `executable` (respawned ones too)."""
    path = Path(f"/proc/{parent_pid}/task/{parent_pid}/children")
    for pid in path.read_text().split():
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(arg.endswith(executable.encode()) for arg in cmdline):
            return int(pid)
    raise LookupError(f"no process of {executable} under {parent_pid}")


def process_state(pid: int) -> str:
    """The state letter of process `pid` (T: stopped, Z: zombie), from /proc/<pid>/stat."""
    return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
