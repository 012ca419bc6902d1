"""Progress of a long run on stderr: elapsed, simulated time, speed factor, ETA.

On a terminal it is a tqdm bar redrawn in place; otherwise (a log file, CI, a pipe) a plain line
every ``PLAIN_PERIOD_S`` seconds of wall time, so a log is neither silent nor flooded with
carriage returns. ``close(complete=True)`` ends both at 100 %; a run that stopped early says where.

A runner calls the object as ``progress(done_ticks, total_ticks)`` whenever it likes (the
systems do every 2000 ticks, from tick 0); bus/contract.py's ``TICK_S`` turns ticks into simulated seconds. The clock
starts at the first call, when the run loop starts, so elapsed time, speed and ETA are the loop's,
not the set-up's; ``close(wall_s=...)`` ends on the runner's own measure of the loop (the ``wall_s``
`adcs sim` prints), so the last progress line and the command's final line give the same figures.
``clock_text`` and ``PLAIN_PERIOD_S`` are shared with the campaign's progress (tools/campaigns/progress.py).
"""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

from bus.contract import TICK_S

PLAIN_PERIOD_S = 10.0            # wall seconds between two plain lines
BAR_FORMAT = ("{desc} {percentage:5.1f}%|{bar:16}| {n:.0f}/{total:.0f} s sim "
              "[elapsed {elapsed}, ETA {remaining}{postfix}]")      # tqdm puts ", " before the postfix
MIN_COLUMNS = 100                # width when the terminal reports none (or an unusably narrow one)


def clock_text(seconds: float) -> str:
    """Wall seconds as ``m:ss``, or ``h:mm:ss`` from an hour (rounded to the second, never negative)."""
    seconds = max(0, int(round(seconds)))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"




class Progress:
    """Callable ``(done, total)`` progress display; see the module docstring."""

    def __init__(self, label: str, stream: TextIO | None = None,
                 tty: bool | None = None, period_s: float = PLAIN_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.period_s = period_s
        self.clock = clock
        self.start = clock()
        self.done = 0
        self.total = 0
        self._last_line = self.start
        self._bar = None
        self._closed = False
        self._started = False
        self._wall_s: float | None = None     # the runner's loop time, once closed with it

    def elapsed_s(self) -> float:
        return self._wall_s if self._wall_s is not None else self.clock() - self.start

    def speed_factor(self) -> float | None:
        """Simulated seconds per wall second so far (None before any time passed)."""
        wall = self.elapsed_s()
        return self.done * TICK_S / wall if wall > 0 and self.done else None

    def eta_s(self) -> float | None:
        """Wall seconds left at the average speed so far."""
        if not self.done or not self.total:
            return None
        return self.elapsed_s() * (self.total - self.done) / self.done

    def __call__(self, done: int, total: int) -> None:
        if self._closed:
            return
        if not self._started:               # the loop starts now: time from here
            self._started = True
            self.start = self._last_line = self.clock()
        self.done, self.total = min(done, total), total
        if self.tty:
            self._draw()
        elif self.clock() - self._last_line >= self.period_s:
            self._last_line = self.clock()
            self._line()

    def _factor_text(self) -> str:
        factor = self.speed_factor()
        return "speed -" if factor is None else f"{factor:.3g}x real time"

    def _draw(self) -> None:
        if self._bar is None:
            import shutil
            from tqdm import tqdm
            columns, rows = shutil.get_terminal_size((MIN_COLUMNS, 24))
            self._bar = tqdm(total=self.total * TICK_S, desc=self.label, file=self.stream,
                             bar_format=BAR_FORMAT, leave=True, mininterval=0.2,
                             ncols=columns if columns >= 40 else MIN_COLUMNS, nrows=max(rows, 2))
        self._bar.n = self.done * TICK_S
        self._bar.set_postfix_str(self._factor_text(), refresh=True)

    def _line(self) -> None:
        eta = self.eta_s()
        pct = 100.0 * self.done / self.total if self.total else 0.0
        self.stream.write(f"{self.label}: {pct:5.1f} %, {self.done * TICK_S:.0f} / "
                          f"{self.total * TICK_S:.0f} s simulated, elapsed {clock_text(self.elapsed_s())}, "
                          f"{self._factor_text()}, ETA {'-' if eta is None else clock_text(eta)}\n")
        self.stream.flush()

    def close(self, complete: bool = True, wall_s: float | None = None) -> None:
        """End the display: at 100 % when ``complete``, else where the run stopped; ``wall_s``: the
        run loop's wall time as the runner measured it (else the time since the first call)."""
        if self._closed:
            return
        self._closed = True
        if wall_s is not None and wall_s > 0:
            self._wall_s = wall_s
        if complete and self.total:
            self.done = self.total
        if self.tty:
            if self._bar is not None:
                self._draw()
                self._bar.close()
            return
        if not self.total:
            return
        if complete:
            self.stream.write(f"{self.label}: 100.0 %, {self.total * TICK_S:.0f} s simulated in "
                              f"{clock_text(self.elapsed_s())}, {self._factor_text()}\n")
        else:
            self.stream.write(f"{self.label}: stopped at {100.0 * self.done / self.total:.1f} %, "
                              f"{self.done * TICK_S:.0f} s simulated\n")
        self.stream.flush()


def bar(label: str) -> Progress:
    """The progress display for a run on stderr (a bar on a terminal, plain lines elsewhere)."""
    return Progress(label)
