"""The ROS domain a graph runs on: a free one unless the user chose, and never a busy one.

Two graphs on one domain talk to each other's nodes (they have the same names), and both
fail. So twokpi-graph and twokpi-demo take a free domain (twokpi/rosdomain.py, the lock
the tests use) when ROS_DOMAIN_ID is not set, and say which; and on any domain they
refuse to start beside another twokpi graph, exit 2, without disturbing it.

A graph of this machine holds its domain's graph lock: a second one finds it held at
once, even if both started at the same time. Where the locks answer for the whole
domain, that is all: the domain was claimed free (by this graph, or by the test run that
started it and holds it) and discovery reaches this machine only, so no graph can be on
it unseen. Elsewhere (a ROS_DOMAIN_ID set by hand, which a graph of another machine or
one started without the lock, by `ros2 launch`, may use; discovery widened to other
machines) a probe listens to discovery for a while (nodes/presence.py): a simulator, a
/clock publisher, any of the graph's node names. A node of the graph's started by hand
on this machine holds its name's node lock on the domain, which refuses the graph too.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass

from twokpi.nodes.presence import present
from twokpi.rosdomain import (
    GRAPH,
    DomainLock,
    claimed_for_us,
    domain_holder,
    graph_holder,
    lock_graph,
    node_holder,
    use_free_domain,
)
from twokpi.rosenv import discovery_stays_here

#: What betrays a running twokpi graph (besides its node names).
TOPICS = ("/clock",)


def take_domain(prog: str, say=print) -> tuple[int, DomainLock | None]:
    """Before rclpy.init: the domain to use (set in the environment); keep the lock."""
    domain_id, lock, chosen = use_free_domain(f"{GRAPH} ({prog})")
    if chosen:
        say(f"ROS_DOMAIN_ID={domain_id}: use it for twokpi-swing / twokpi-view in another "
            f"terminal (export ROS_DOMAIN_ID={domain_id})")
    return domain_id, lock


def locks_answer(domain_id: int, lock: DomainLock | None, own_peers: bool = False) -> bool:
    """Whether the locks alone tell if the domain has a twokpi graph (module docstring)."""
    return claimed_for_us(domain_id, lock) and discovery_stays_here(own_peers=own_peers)


@dataclass
class GraphDomain:
    """What a graph holds on its domain for as long as it runs."""

    context: object  # the initialised rclpy Context
    graph_lock: DomainLock


def _refusal(prog: str, domain_id: int, found: list[str]) -> str:
    return (f"{prog}: ROS_DOMAIN_ID={domain_id} already has a twokpi graph ({', '.join(found)}); "
            "not starting a second one on it. Unset ROS_DOMAIN_ID to get a free domain, or "
            "choose another: export ROS_DOMAIN_ID=N (1..101)")


def open_graph_domain(prog: str, domain_id: int, lock: DomainLock | None, graph,
                      own_peers: bool = False,
                      phase: Callable[[str], None] = lambda _: None) -> GraphDomain | None:
    """The graph lock and an initialised rclpy context for `graph` on its domain, or
    None (said on stderr) if the domain already has a twokpi graph."""
    import rclpy

    graph_lock = lock_graph(domain_id, f"{GRAPH} ({prog})")
    # A domain lock held by another process running graphs (a benchmark's, one of a
    # graph from before graph locks) betrays a graph too.
    holder = graph_holder(domain_id) if graph_lock is None else (
        domain_holder(domain_id) if lock is None else None)
    if graph_lock is None or (holder and GRAPH in holder):
        who = f"pid {holder.split()[0]}" if holder else "another process"
        if graph_lock:
            graph_lock.handle.close()
        print(_refusal(prog, domain_id, [f"{who} holds its lock"]), file=sys.stderr)
        return None
    by_hand = [f"node {n} (pid {h.split()[0]} holds its lock)" for _, n in graph.nodes()
               if (h := node_holder(domain_id, n))]
    if by_hand:
        graph_lock.handle.close()
        print(_refusal(prog, domain_id, by_hand), file=sys.stderr)
        return None
    phase("domain's graph lock taken")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    phase("rclpy initialised")
    if locks_answer(domain_id, lock, own_peers):
        phase("domain checked by its locks: no other graph")
        return GraphDomain(context, graph_lock)
    found = present(context, [n for _, n in graph.nodes()], TOPICS)
    if found:
        print(_refusal(prog, domain_id, found), file=sys.stderr)
        context.try_shutdown()
        return None
    phase("domain checked by discovery: no other graph")
    return GraphDomain(context, graph_lock)
