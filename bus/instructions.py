"""Instructions a piece of Python executes, counted by callgrind (valgrind), not timed.

Wall time on a shared machine swings; an instruction count does not. :func:`count` runs
``python -c CODE`` under ``valgrind --tool=callgrind --collect-atstart=no``: the child builds what
it needs, then calls :func:`measured` with the work to count, which runs it inside a C function
that switches collection on and off around it (bus/c/measured_region.c: callgrind's client requests,
valgrind's <valgrind/callgrind.h>). Imports, set-up and exit are not counted.
"""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

from bus.cbuild import CBuildError, shared_library

SOURCE = Path(__file__).with_name("c") / "measured_region.c"


def measured(work: Callable[[], None]) -> None:
    """Run ``work()`` with callgrind collecting (what a callgrind run of :func:`count` counts)."""
    lib = ctypes.CDLL(str(shared_library("measuredregion", [SOURCE], libs=())))
    callback = ctypes.CFUNCTYPE(None)(work)
    lib.adcs_measured_region(callback)


def available() -> str | None:
    """None when valgrind is installed, else why instructions cannot be counted."""
    if not shutil.which("valgrind"):
        return "valgrind not found (apt-get install valgrind)"
    try:
        shared_library("measuredregion", [SOURCE], libs=())
    except CBuildError as exc:
        return f"the measured region does not build (valgrind's headers?): {str(exc).splitlines()[-1]}"
    return None


def count(code: str, timeout_s: float = 3600.0, cwd: Path | None = None) -> int:
    """Instructions executed inside :func:`measured` by ``python -c code`` (its own interpreter)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        done = subprocess.run(["valgrind", "--tool=callgrind", "--collect-atstart=no", f"--callgrind-out-file={out}",
                               sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=timeout_s, cwd=cwd)
        if done.returncode != 0:
            raise RuntimeError(f"callgrind run failed ({done.returncode}): {done.stderr.strip()[-400:]}")
        m = re.search(r"^(?:summary|totals): (\d+)", out.read_text(), re.M)
        if m is None:
            raise RuntimeError("callgrind wrote no instruction total")
        return int(m.group(1))
