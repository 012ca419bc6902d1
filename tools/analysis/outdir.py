"""An output folder owned by one run at a time.

``claim(out)`` creates the folder, checks that it can be written, and takes an exclusive
``flock`` on ``OUT/.adcs.lock`` (holding the owner's pid) for as long as the run lasts. A second
run into the same folder is refused at once with a message naming the owner, instead of two runs
interleaving their CSV rows and bus log lines. The kernel drops the lock when the owner exits,
however it exits (kill -9 included), so a stale lock file never blocks the next run.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

LOCK_NAME = ".adcs.lock"


class OutputFolder:
    """A claimed output folder; ``release()`` (or leaving the ``with`` block) frees it."""

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)          # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> "OutputFolder":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def claim(path: Path, flag: str = "--out") -> OutputFolder:
    """Create ``path`` if needed and own it; ValueError naming ``flag`` if it cannot be had."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {path}: is a file; expected a folder (new, or one a previous run wrote)")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot write there ({exc.strerror or exc}); "
                         "expected a writable folder") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        owner = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
        os.close(fd)
        raise ValueError(f"{flag} {path}: in use by another run (pid {owner}); expected a folder "
                         "no other run is writing (wait for it, or choose another --out)") from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
    except OSError as exc:
        os.close(fd)
        raise ValueError(f"{flag} {path}: cannot write there ({exc.strerror or exc}); "
                         "expected a writable folder with free space") from None
    return OutputFolder(path, fd)
