"""The one reader of secret key files (the MAVLink signing key, its passphrase file, the SecOC key).

A key file must be a regular file (a FIFO would block the reader forever, a device such as
/dev/zero never ends), at most MAX_KEY_FILE_BYTES long (the longest key format here is 128 hex
digits; a passphrase line fits easily), and private to its owner: a file that group or others may
read or write is refused, as ssh refuses an unprotected private key (``chmod 600 FILE``). The same
permission rule covers a key written inline in another file (a scenario's ``secoc_key``):
``check_private`` on that file.

The file is opened non-blocking (so opening a FIFO returns at once) and checked on the open
descriptor (fstat), so what is checked is what is read.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Callable, TypeVar

T = TypeVar("T")

MAX_KEY_FILE_BYTES = 4096


def _mode_problem(mode: int, path: Path) -> str | None:
    if os.name != "posix" or not mode & 0o077:
        return None
    return f"mode {mode:04o} lets others read or write it; expected mode 0600 (chmod 600 {path})"


def check_private(path: str | os.PathLike, what: str) -> None:
    """ValueError unless only the owner may read or write ``path`` (POSIX modes; ssh's rule)."""
    problem = _mode_problem(stat.S_IMODE(os.stat(path).st_mode), Path(path))
    if problem:
        raise ValueError(f"{what} {path}: {problem}")


def read_private(path: str | os.PathLike, what: str, expected: str, parse: Callable[[bytes], T]) -> T:
    """``parse`` of the bytes of the key file ``path``; ValueError naming ``what``, the file and the
    ``expected`` content when it is missing, unreadable, not a regular file or too long, else what
    ``parse`` raises for malformed content, else when it is not private."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ValueError(f"{what} {p}: not found (expected {expected})") from None
    except OSError as exc:
        raise ValueError(f"{what} {p}: cannot be read ({exc.strerror or exc}); expected {expected}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a directory" if stat.S_ISDIR(st.st_mode)
                    else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a socket")
            raise ValueError(f"{what} {p}: {kind}, not a regular file; expected {expected}")
        if st.st_size > MAX_KEY_FILE_BYTES:
            raise ValueError(f"{what} {p}: {st.st_size} bytes; expected {expected} (at most "
                             f"{MAX_KEY_FILE_BYTES} bytes)")
        try:
            data = os.read(fd, MAX_KEY_FILE_BYTES + 1)
        except OSError as exc:
            raise ValueError(f"{what} {p}: cannot be read ({exc.strerror or exc}); expected {expected}") from None
    finally:
        os.close(fd)
    if len(data) > MAX_KEY_FILE_BYTES:
        raise ValueError(f"{what} {p}: longer than {MAX_KEY_FILE_BYTES} bytes; expected {expected}")
    value = parse(data)
    problem = _mode_problem(stat.S_IMODE(st.st_mode), p)
    if problem:
        raise ValueError(f"{what} {p}: {problem}")
    return value
