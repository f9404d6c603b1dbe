"""Import pybullet without its build-time line (keeps CLI output clean)."""

import ctypes
import os
import sys


def import_pybullet():
    """Return the pybullet module, silencing what its import prints (on fd 2 in 3.2.7).

    Both file descriptors 1 and 2 go to /dev/null during the import only; an import
    error still raises normally.
    """
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            import pybullet
            # Anything left in C's stdio buffers must go out while still silenced.
            ctypes.CDLL(None).fflush(None)
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)
    return pybullet
