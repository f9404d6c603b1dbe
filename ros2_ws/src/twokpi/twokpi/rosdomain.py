"""A ROS_DOMAIN_ID no other test or benchmark run on this machine holds at the same time.

Each candidate id is guarded by an advisory lock file; the lock is held for the life of
the process, so parallel runs never share a domain (and never see each other's nodes).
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


@dataclass
class DomainLock:
    domain_id: int
    handle: IO


def claim_domain_id() -> DomainLock:
    """Lock and return a free domain id, trying the candidates in random order."""
    ids = list(_CANDIDATES)
    random.SystemRandom().shuffle(ids)
    for domain_id in ids:
        handle = open(_LOCK_DIR / f"twokpi-ros-domain-{domain_id}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return DomainLock(domain_id, handle)
    raise RuntimeError("every ROS domain id 1..101 is held by another test run")
