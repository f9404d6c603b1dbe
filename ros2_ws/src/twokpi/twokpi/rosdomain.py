"""ROS_DOMAIN_IDs that no other twokpi graph, test or benchmark run on this machine holds.

Each candidate id is guarded by an advisory lock file (`twokpi-ros-domain-<id>.lock` in
$TMPDIR, default /tmp); the lock is held for the life of the process, so parallel runs
never share a domain (and never see each other's nodes). The file says who holds it
(pid and what, e.g. "twokpi-graph"), so that a tool started in another terminal can
find a graph's domain (`held_domains`) or tell the user which one to export.

User commands (twokpi-graph, twokpi-demo, the benchmarks) call `use_free_domain`: a
ROS_DOMAIN_ID the user set is used as is (and locked if free, so that no automatic
choice lands on it); otherwise a free one is claimed and put in the environment, with
CLAIMED_ENV naming it, so that the processes started from there (a test run's graphs)
know that their domain was free when it was claimed and is held for them.

A graph also holds its domain's *graph lock* (`lock_graph`, `twokpi-ros-graph-<id>.lock`)
for its life, whoever holds the domain's lock (a test run holds the domain its graphs
run on): a second graph of this machine on the domain finds it held, at once. A node
started by hand (not by a graph) holds its name's *node lock* on its domain
(`lock_node`, `twokpi-ros-node-<id>-<name>.lock`): a second node of that name, or a graph
of a node of that name, finds it held.
"""

from __future__ import annotations

import fcntl
import os
import random
from dataclasses import dataclass
from pathlib import Path
from typing import IO

# Fast DDS maps domains 0..101 onto ports below the ephemeral range on Linux.
_CANDIDATES = range(1, 102)
_LOCK_DIR = Path(os.environ.get("TMPDIR", "/tmp"))
#: Every domain id a graph lock can be taken for (the ids Fast DDS takes on Linux).
_GRAPH_IDS = range(0, 233)
#: The holder text of a lock taken by a graph (what `held_domains` looks for).
GRAPH = "twokpi graph"
#: Set (to the id) by `claim_domain` for the processes started by the claimer.
CLAIMED_ENV = "TWOKPI_DOMAIN_CLAIMED"


@dataclass
class DomainLock:
    domain_id: int
    handle: IO
    #: Taken as a free domain chosen here, not as a ROS_DOMAIN_ID the user set.
    claimed: bool = False


def _lock_path(domain_id: int) -> Path:
    return _LOCK_DIR / f"twokpi-ros-domain-{domain_id}.lock"


def _graph_lock_path(domain_id: int) -> Path:
    return _LOCK_DIR / f"twokpi-ros-graph-{domain_id}.lock"


def _node_lock_path(domain_id: int, name: str) -> Path:
    return _LOCK_DIR / f"twokpi-ros-node-{domain_id}-{name}.lock"


def lock_domain_id(domain_id: int, holder: str = "") -> DomainLock | None:
    """Lock `domain_id` for this process, noting `holder`; None if another process has it."""
    return _lock(_lock_path(domain_id), domain_id, holder)


def lock_graph(domain_id: int, holder: str) -> DomainLock | None:
    """The graph lock of `domain_id` for this process; None if another graph has it."""
    return _lock(_graph_lock_path(domain_id), domain_id, holder)


def lock_node(domain_id: int, name: str, holder: str) -> DomainLock | None:
    """The node lock of `name` (a ROS node name: letters, digits, underscores) on
    `domain_id` for this process; None if another process has it."""
    return _lock(_node_lock_path(domain_id, name), domain_id, holder)


def _lock(path: Path, domain_id: int, holder: str) -> DomainLock | None:
    handle = open(path, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()} {holder}\n")
    handle.flush()
    return DomainLock(domain_id, handle)


def claim_domain_id(holder: str = "") -> DomainLock:
    """Lock and return a free domain id, trying the candidates in random order."""
    ids = list(_CANDIDATES)
    random.SystemRandom().shuffle(ids)
    for domain_id in ids:
        lock = lock_domain_id(domain_id, holder)
        if lock is not None:
            lock.claimed = True
            return lock
    raise RuntimeError("every ROS domain id 1..101 is held by another twokpi run")


def claim_domain(holder: str = "") -> DomainLock:
    """Claim a free domain and make it this process's and its children's: ROS_DOMAIN_ID
    and CLAIMED_ENV in the environment."""
    lock = claim_domain_id(holder)
    os.environ["ROS_DOMAIN_ID"] = os.environ[CLAIMED_ENV] = str(lock.domain_id)
    return lock


def claimed_for_us(domain_id: int, lock: DomainLock | None) -> bool:
    """Whether `domain_id` was claimed free, by this process (its `lock`) or by the one
    that started it and holds its lock (CLAIMED_ENV, `lock` None: held by another),
    rather than set by hand."""
    if lock is not None:
        return lock.claimed
    return os.environ.get(CLAIMED_ENV) == str(domain_id)


def _holder(path: Path) -> str | None:
    """The holder text of the lock file `path` if a process holds it now, else None."""
    try:
        with open(path) as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:  # held: by whom?
                return handle.read().strip()
            fcntl.flock(handle, fcntl.LOCK_UN)
    except OSError:
        pass
    return None


def domain_holder(domain_id: int) -> str | None:
    """"pid holder" of the lock of `domain_id` if a process holds it, else None."""
    return _holder(_lock_path(domain_id))


def graph_holder(domain_id: int) -> str | None:
    """"pid holder" of the graph lock of `domain_id` if a graph holds it, else None."""
    return _holder(_graph_lock_path(domain_id))


def node_holder(domain_id: int, name: str) -> str | None:
    """"pid holder" of the node lock of `name` on `domain_id` if a process holds it."""
    return _holder(_node_lock_path(domain_id, name))


def held_domains(holder: str = GRAPH) -> dict[int, str]:
    """Domain id -> "pid holder" of every lock held now, a domain's or a graph's, whose
    holder text has `holder` (a graph's lock first)."""
    out = {}
    for domain_id in _GRAPH_IDS:
        paths = [_graph_lock_path(domain_id)] + (
            [_lock_path(domain_id)] if domain_id in _CANDIDATES else [])
        for path in paths:
            text = _holder(path)
            if text is not None and holder in text:
                out[domain_id] = text
                break
    return out


def use_free_domain(holder: str) -> tuple[int, DomainLock | None, bool]:
    """(domain id, lock or None, chosen here): the user's ROS_DOMAIN_ID, else a free one.

    The lock must be kept referenced for as long as the domain is in use.
    """
    if os.environ.get("ROS_DOMAIN_ID"):
        domain_id = int(os.environ["ROS_DOMAIN_ID"])
        lock = lock_domain_id(domain_id, holder) if domain_id in _CANDIDATES else None
        return domain_id, lock, False
    lock = claim_domain(holder)
    return lock.domain_id, lock, True
