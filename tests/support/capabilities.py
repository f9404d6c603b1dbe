"""What the tests that need a capability skip on: the capability itself, tried the way
the product tries it, never who the user is (root in a container can be refused both).

Each answer is '' (allowed) or the refusal, said in the skip's reason.
"""

from __future__ import annotations

import functools
import subprocess
import sys

from twokpi.nodes.realtime import check_fifo
from twokpi_bringup import hosts
from twokpi_bringup.graph import REALTIME_PRIORITY


@functools.cache
def fifo_refused() -> str:
    """Why the realtime graph's control chain could not run under SCHED_FIFO here."""
    try:
        check_fifo(REALTIME_PRIORITY)
    except PermissionError as err:
        return str(err)
    return ""


@functools.cache
def netns_refused() -> str:
    """Why `twokpi-graph --hosts` could not make its network namespaces here."""
    return hosts.netns_refused()


#: prctl's option and the capability of the privilege tests (linux/prctl.h, capability.h).
PR_CAPBSET_DROP, CAP_SYS_NICE = 24, 23


def drop_sys_nice():
    """In a child before exec: no CAP_SYS_NICE (out of the bounding set, so the command
    loses it) and an rtprio limit of 0, as for an ordinary user."""
    import ctypes
    import resource

    if ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_CAPBSET_DROP, CAP_SYS_NICE) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))


@functools.cache
def unprivileged_refused() -> str:
    """Why a test could not run a command without the SCHED_FIFO privilege here: '' where
    it can, by dropping it (CAP_SETPCAP needed) or because it is refused anyway."""
    if fifo_refused():
        return ""
    try:
        subprocess.run([sys.executable, "-c", ""], preexec_fn=drop_sys_nice, check=True,
                       timeout=60)
    except (subprocess.SubprocessError, OSError) as err:
        return f"cannot drop CAP_SYS_NICE for a command: {err}"
    return ""


def unprivileged():
    """preexec_fn of a command run without the privilege (None where it has none)."""
    return None if fifo_refused() else drop_sys_nice
