"""`twokpi-graph --hosts` run as the user runs it, and commands on its hosts.

The test process stays in the root namespace with no ROS of its own there; everything
ROS runs inside the hosts' namespaces, started through the user's commands
(`twokpi-graph --hosts`, `twokpi-hosts exec HOST -- ...`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from twokpi.testing import GraphScript
from twokpi_bringup import hosts as netns

BIN = Path(sys.executable).parent


def root_links() -> list[str]:
    """Names of the root namespace's interfaces (what must never change)."""
    out = subprocess.run(["ip", "-j", "link", "show"], capture_output=True, text=True,
                         check=True).stdout
    return sorted(link["ifname"] for link in json.loads(out))


def root_routes() -> list[str]:
    out = subprocess.run(["ip", "-j", "route", "show", "table", "all"], capture_output=True,
                         text=True, check=True).stdout
    return sorted(json.dumps(r, sort_keys=True) for r in json.loads(out))


class SplitGraph(GraphScript):
    """The graph process (twokpi.testing.GraphScript: its output lines, also in `log`)."""

    def __init__(self, log: Path, *args: str):
        super().__init__(log, "--hosts", *args)
        self.run_id = self.wait_for(r"run id (\S+)", 60.0).group(1)
        self.hosts = netns.Hosts(self.run_id)

    def exec(self, host: str, *cmd: str, **kw) -> subprocess.Popen:
        """Start `cmd` on `host` through `twokpi-hosts exec`."""
        return subprocess.Popen([str(BIN / "twokpi-hosts"), "exec", "--run", self.run_id, host,
                                 "--", *cmd], env=dict(os.environ, PYTHONUNBUFFERED="1"),
                                stdout=subprocess.PIPE, text=True, **kw)

    def swing(self, *args: str, timeout: float = 300.0) -> dict:
        """twokpi-swing ARGS --json on the control host; its outcome."""
        proc = self.exec(netns.CONTROL, str(BIN / "twokpi-swing"), *args, "--json")
        out, _ = proc.communicate(timeout=timeout)
        return json.loads(out)

    def stop(self, timeout: float = 120.0) -> tuple[int, str]:
        """GraphScript.stop, with longer to stop: the hosts are taken down too."""
        return super().stop(timeout)
