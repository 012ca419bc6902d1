"""Workers die with the process that started them (a Dask preload for LocalCluster workers).

The parent exports ``PARENT_ENV`` (its pid) before it starts the cluster; each worker process, at
start-up, asks the kernel to SIGKILL it when its parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux)
and also runs a watchdog thread that kills it once its parent pid changes (re-parented: the parent
is gone, however it died; kill -9 included). Workers of an existing cluster (--scheduler) are not
ours and get neither.
"""
from __future__ import annotations

import os
import signal
import threading

from tools.parent_death import die_with_parent

PARENT_ENV = "ADCS_MC_PARENT_PID"
WATCH_PERIOD_S = 0.5


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _watch(parent: int) -> None:
    stop = threading.Event()
    while not stop.wait(WATCH_PERIOD_S):
        if os.getppid() != parent:
            _die()


def arm(parent: int) -> None:
    """Die when ``parent`` (this process's parent) dies."""
    die_with_parent()
    if os.getppid() != parent:      # it died before the death signal was armed
        _die()
    threading.Thread(target=_watch, args=(parent,), name="adcs-lifeline", daemon=True).start()


def dask_setup(worker=None) -> None:
    """Dask preload hook (``preload=["tools.campaigns.lifeline"]``)."""
    parent = os.environ.get(PARENT_ENV)
    if parent and parent.isdigit():
        arm(int(parent))
