"""Process settings that keep a node's per-message path free of long pauses.

- `freeze_startup`: after start-up (the model, the URDF, pybullet, rclpy's message
  classes: most of a node's objects), one full collection and `gc.freeze()` move
  everything into the collector's permanent generation, so the collections that
  messages trigger later only walk what was allocated since, not the whole heap.
- `lock_memory` (opt-in, TWOKPI_MLOCK=1): mlockall(MCL_CURRENT | MCL_FUTURE), so no
  page of the process is paged out or faulted in late; needs CAP_IPC_LOCK or a large
  enough RLIMIT_MEMLOCK, and says so in one line when it cannot.
- `set_fifo` (opt-in, TWOKPI_FIFO_PRIORITY=N, which `twokpi-graph --fifo N` sets for
  the control chain): SCHED_FIFO at priority N for every thread of the process (the
  Python thread and Fast DDS's), applied once the node is built and about to spin, so
  that start-up (imports, URDF, discovery) runs at normal priority; threads made later
  (the simulator's pacing thread) inherit it. Like ros2_control's `thread_priority`:
  a node that is woken takes a core at once instead of queueing behind other work.
"""

from __future__ import annotations

import ctypes
import gc
import os
import sys

MCL_CURRENT, MCL_FUTURE = 1, 2
FIFO_ENV = "TWOKPI_FIFO_PRIORITY"
#: SCHED_FIFO priorities the nodes accept: above 0 (normal scheduling), below the
#: kernel's own per-CPU threads (99).
FIFO_RANGE = (1, 98)


def freeze_startup() -> None:
    gc.collect()
    gc.freeze()
    if os.environ.get("TWOKPI_MLOCK") == "1":
        lock_memory()


def lock_memory() -> bool:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        err = ctypes.get_errno()
        print(f"{os.path.basename(sys.argv[0])}: mlockall failed ({os.strerror(err)}): "
              "memory not locked", file=sys.stderr)
        return False
    return True


def fifo_priority(text: str | None) -> int:
    """The SCHED_FIFO priority `text` asks for (0, empty or None: normal scheduling);
    ValueError with the reason for anything but an integer in FIFO_RANGE."""
    if text in (None, "", "0"):
        return 0
    low, high = FIFO_RANGE
    try:
        priority = int(text)
    except ValueError:
        priority = -1
    if not low <= priority <= high:
        raise ValueError(f"expected a priority from {low} to {high} (0: normal "
                         f"scheduling), got {text!r}")
    return priority


def set_fifo(priority: int, pid: int | str = "self") -> None:
    """SCHED_FIFO at `priority` for every thread of process `pid`; PermissionError with
    what it needs when the kernel refuses."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
        except PermissionError:
            raise PermissionError(_refused(priority)) from None


def check_fifo(priority: int) -> None:
    """PermissionError saying what is missing if this process may not use SCHED_FIFO at
    `priority` (tried on the calling thread, then undone)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        raise PermissionError(_refused(priority)) from None
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _refused(priority: int) -> str:
    return (f"SCHED_FIFO priority {priority} refused: it needs root, CAP_SYS_NICE, or an "
            "rtprio limit (ulimit -r) of at least that")
