"""Whether some nodes or publishers are already on the ROS graph (domain) we joined.

A node started by hand first takes its name's node lock on its domain (twokpi/rosdomain.py;
`claim_node_name`): held by another process, the name is taken, said at once. Where the
locks answer for the whole domain (claimed free for us, discovery on this machine only,
no graph holding the domain's graph lock), that is all. Elsewhere `present` watches:
a probe node, which ignores the command line's remappings and serves nothing, watches
discovery for up to `wait` wall seconds: joining a domain makes its participants
announce themselves to the newcomer at once, so a running graph is seen within a
fraction of a second on one machine; the wait is for a loaded one (2.5 s was too
short with a load average of 15 on 2 cores).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable

from twokpi.rosdomain import DomainLock, claimed_for_us, graph_holder, lock_node, node_holder
from twokpi.rosenv import discovery_stays_here

#: Wall seconds to watch discovery before concluding that nothing is there.
DISCOVERY_WAIT = 4.0


def present(context, node_names: Iterable[str] = (), topics: Iterable[str] = (),
            wait: float = DISCOVERY_WAIT) -> list[str]:
    """What of `node_names` (nodes) and `topics` (publishers of them) is on the graph:
    e.g. ["node sim", "a /clock publisher"]; [] if none was seen within `wait`."""
    from rclpy.node import Node

    names, topics = set(node_names), tuple(topics)
    probe = Node(f"twokpi_presence_probe_{os.getpid()}", context=context,
                 use_global_arguments=False, start_parameter_services=False)
    try:
        deadline = time.monotonic() + wait
        while True:
            found = [f"node {n}" for n in sorted(names & set(probe.get_node_names()))]
            found += [f"a {t} publisher" for t in topics if probe.count_publishers(t)]
            if found or time.monotonic() >= deadline:
                return found
            time.sleep(0.05)  # discovery runs in DDS's own threads: nothing to spin
    finally:
        probe.destroy_node()


class NameTaken(Exception):
    """A node of this name is already on the domain: what says so."""


def claim_node_name(context, name: str) -> DomainLock:
    """The node lock of `name` on this process's domain, held for the process's life,
    once no node of that name is on the domain (module docstring); NameTaken if one is."""
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 0)
    lock = lock_node(domain, name, f"node {name}")
    if lock is None:
        holder = node_holder(domain, name)
        raise NameTaken(f"pid {holder.split()[0]} of this machine" if holder else "its lock")
    answered = (claimed_for_us(domain, None) and discovery_stays_here()
                and graph_holder(domain) is None)
    if not answered and present(context, [name]):
        lock.handle.close()
        raise NameTaken("discovery")
    return lock
