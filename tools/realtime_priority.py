"""Real-time priority for a paced run: SCHED_FIFO and locked memory, where the OS permits them.

``--priority N`` (with ``--realtime``) asks Linux for the SCHED_FIFO policy at priority N (1..99,
``sched_setscheduler(2)``), so a runnable pacing loop preempts every normal (SCHED_OTHER) process,
and for ``mlockall(MCL_CURRENT | MCL_FUTURE)`` (``mlockall(2)``), so no page of the run is paged out
and faulted back in the middle of a tick. Either may be refused (no root, no CAP_SYS_NICE or
rtprio limit, no CAP_IPC_LOCK with a finite ``ulimit -l``): then one note line says what was
not granted and why, and the run goes on at normal priority; it never fails for that.

Memory is locked only with CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK: with MCL_FUTURE under a
finite limit, allocations beyond it would fail later, mid-run, as MemoryError.
What it changes on this machine, beside the machine's own floor: docs/real-time-and-processes.md.
"""
from __future__ import annotations

import argparse
import ctypes
import errno
import os
import resource
import sys

MCL_CURRENT, MCL_FUTURE = 1, 2      # <sys/mman.h> on Linux
CAP_IPC_LOCK = 14                   # <linux/capability.h>


def priority_number(text: str) -> int:
    """argparse type: a SCHED_FIFO priority in the range this OS accepts (Linux: 1..99)."""
    lo, hi = _fifo_range()
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; expected a SCHED_FIFO priority "
                                         f"{lo}..{hi}") from None
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"{value}: expected a SCHED_FIFO priority {lo}..{hi}")
    return value


def _fifo_range() -> tuple[int, int]:
    if not hasattr(os, "SCHED_FIFO"):
        return 1, 99
    return os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)


REALTIME_HELP = "with --realtime: "
PROCESS_HELP = ("with --realtime, or in lockstep across processes (each tick then waits for the other "
                "processes' wake-ups, which a loaded machine delays by ms): ")


def add_argument(parser: argparse.ArgumentParser, when: str = REALTIME_HELP) -> None:
    parser.add_argument("--priority", type=priority_number, default=None, metavar="N",
                        help=when + "run at SCHED_FIFO priority N (1..99) with memory locked, where the OS "
                                    "permits it (else a one-line note and normal priority)")


def apply_from_args(args: argparse.Namespace, who: str, needs_realtime: bool = True) -> None:
    """Apply ``args.priority``; ValueError (exit 2) if it needs --realtime and was given without."""
    if args.priority is None:
        return
    if needs_realtime and not args.realtime:
        raise ValueError(f"--priority {args.priority}: has no effect without --realtime (lockstep waits for "
                         "nobody's clock); expected --realtime --priority N")
    notes = apply(args.priority)
    fifo = hasattr(os, "SCHED_FIFO") and os.sched_getscheduler(0) == os.SCHED_FIFO
    if fifo and getattr(args, "busy_wait", False) and rt_throttled():
        notes.append("--busy-wait under SCHED_FIFO: the kernel's real-time throttling "
                     "(/proc/sys/kernel/sched_rt_runtime_us) stops a process that never sleeps ~50 ms each "
                     "second; leave --busy-wait off (sleep-then-spin)")
    for note in notes:
        print(f"{who}: {note}", file=sys.stderr, flush=True)


def rt_throttled() -> bool:
    """True if the kernel limits real-time tasks to less than the whole of each period."""
    try:
        with open("/proc/sys/kernel/sched_rt_runtime_us", encoding="ascii") as f:
            return int(f.read()) >= 0
    except (OSError, ValueError):
        return False


def apply(priority: int) -> list[str]:
    """SCHED_FIFO at ``priority`` for this thread (and the threads it starts later), then memory
    locked; returns one note per part the OS refused (empty: both granted)."""
    notes = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except AttributeError:
        notes.append(f"--priority {priority}: SCHED_FIFO is not available on this OS; running at normal priority")
    except OSError as exc:
        notes.append(f"--priority {priority}: SCHED_FIFO not permitted ({errno.errorcode.get(exc.errno, exc.errno)}: "
                     "needs root, CAP_SYS_NICE or an rtprio limit); running at normal priority")
    note = lock_memory()
    if note:
        notes.append(note)
    return notes


def lock_memory() -> str | None:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)`` if it can hold for the whole run; else the reason."""
    soft, _hard = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if not (_has_capability(CAP_IPC_LOCK) or soft == resource.RLIM_INFINITY):
        return (f"memory not locked: no CAP_IPC_LOCK and RLIMIT_MEMLOCK is {soft} bytes (ulimit -l); "
                "pages may be swapped out mid-run")
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            code = ctypes.get_errno()
            return f"memory not locked: mlockall failed ({errno.errorcode.get(code, code)})"
    except (OSError, AttributeError) as exc:
        return f"memory not locked: mlockall unavailable ({exc})"
    return None


def _has_capability(bit: int) -> bool:
    """True if this process's effective capability set holds ``bit`` (Linux /proc/self/status)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("CapEff:"):
                    return bool(int(line.split()[1], 16) >> bit & 1)
    except OSError:
        pass
    return False
