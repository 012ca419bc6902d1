"""An output folder owned by one run at a time.

``claim(out)`` creates the folder, checks that it can be written, and takes an exclusive
``flock`` on ``OUT/.adcs.lock`` (holding the owner's pid) for as long as the run lasts. A second
run into the same folder is refused at once with a message naming the owner, instead of two runs
interleaving their CSV rows and bus log lines. The kernel drops the lock when the owner exits,
however it exits (kill -9 included), so a stale lock file never blocks the next run.

A run that ends normally (``release()``, the end of the ``with`` block, an exception unwinding it)
removes the lock file while it still holds the lock, so a finished folder holds only results. A
claimer that opened the file just before that removal holds a lock on a file no longer in the
folder: ``claim`` checks that the path still names the file it locked and tries again otherwise.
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
            try:
                (self.path / LOCK_NAME).unlink(missing_ok=True)     # still locked: nobody else owns it
            except OSError:
                pass                    # a folder made read-only meanwhile: the lock file stays, harmless
            os.close(self._fd)          # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> "OutputFolder":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


CLAIM_ATTEMPTS = 8                # lock files removed under us in a row before we give up


def claim(path: Path, flag: str = "--out") -> OutputFolder:
    """Create ``path`` if needed and own it; ValueError naming ``flag`` if it cannot be had."""
    path = Path(path)
    for _ in range(CLAIM_ATTEMPTS):
        folder = _claim_once(path, flag)
        if folder is not None:
            return folder
    raise ValueError(f"{flag} {path}: its lock file kept being removed by other runs; expected a folder "
                     "no other run is writing (choose another --out)")


def _claim_once(path: Path, flag: str) -> OutputFolder | None:
    """One attempt: the claimed folder, or None when the locked file left the folder meanwhile."""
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
        same = os.stat(path / LOCK_NAME).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        same = False
    if not same:                        # its previous owner removed it on release: lock the new one
        os.close(fd)
        return None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
    except OSError as exc:
        os.close(fd)
        raise ValueError(f"{flag} {path}: cannot write there ({exc.strerror or exc}); "
                         "expected a writable folder with free space") from None
    return OutputFolder(path, fd)
