"""Reading a bus log from outside (`adcs bus decode|stats`): any format python-can's LogReader knows
(candump .log, .asc, .blf, ...). A file it cannot read is one ValueError naming the file and, for
candump text, the line and what a line looks like; never a traceback from the reader."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import can

CANDUMP_SUFFIXES = (".log", ".candump")


def read_bus_log(path: Path) -> Iterator[can.Message]:
    """The frames of a bus log; a file python-can cannot read is a ValueError naming it (and, for
    candump text, the line and what a line looks like), never a traceback from the reader."""
    if not path.is_file():
        raise FileNotFoundError(f"bus log not found: {path}")
    try:
        reader = can.LogReader(str(path))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except Exception as exc:          # an unknown suffix, a header python-can cannot parse
        raise ValueError(_unreadable(path, 0, exc)) from None
    n = 0
    try:
        for msg in reader:
            yield msg
            n += 1
    except Exception as exc:          # the reader of an outside file: whatever it raises is bad input
        raise ValueError(_unreadable(path, n, exc)) from None
    finally:
        reader.stop()


def _unreadable(path: Path, frames_read: int, exc: Exception) -> str:
    reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    if path.suffix.lower() in CANDUMP_SUFFIXES:
        try:
            with open(path, encoding="utf-8", errors="replace") as f:
                seen = 0
                for lineno, line in enumerate(f, 1):
                    if line.strip():
                        if seen == frames_read:
                            return (f"{path}:{lineno}: malformed candump line {line.strip()[:60]!r} ({reason}); "
                                    "expected '(SECONDS) CHANNEL ID#HEXDATA', e.g. '(0.005000) can0 080#0100000027'")
                        seen += 1
        except OSError:
            pass
    return (f"{path}: not a readable {path.suffix or 'bus'} log after {frames_read} frames ({reason}); "
            "expected a bus log python-can reads (.log candump, .asc, .blf, ...)")
