"""A child process that dies with its parent: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (Linux, man 2
prctl), asked by the child itself, so a killed parent (kill -9 included) leaves no child behind.
Used by the campaign's Dask workers (tools/campaigns/lifeline.py, with a watchdog besides) and by
the QEMU wheel boards (tools/composition/qemu_board.py, in the child before exec)."""
from __future__ import annotations

import ctypes
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies; False where it cannot (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
