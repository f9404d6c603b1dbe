"""What the tests that need a capability skip on: the capability itself, tried the way
the product tries it, never who the user is (root in a container can be refused both).

Each answer is '' (allowed) or the refusal, said in the skip's reason.
"""

from __future__ import annotations

import functools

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
