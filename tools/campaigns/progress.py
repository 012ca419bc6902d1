"""Campaign progress on stderr: runs done of total, failed, rate (runs/h) and ETA.

A tqdm bar on a terminal, otherwise a plain line every ``period_s`` (as tools/analysis/progress.py does for
one run) and one at the end.
"""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

from tools.analysis.progress import PLAIN_PERIOD_S, clock_text


class CampaignProgress:
    """``update(ok=...)`` per finished run; ``refresh()`` whenever; ``close()`` at the end."""

    def __init__(self, label: str, total: int, already: int = 0, stream: TextIO | None = None,
                 tty: bool | None = None, period_s: float = PLAIN_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label, self.total, self.already = label, total, already
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.period_s, self.clock = period_s, clock
        self.start = self._last = clock()
        self.done = self.failed = 0
        self._bar = None

    def rate_per_h(self) -> float | None:
        wall = self.clock() - self.start
        return 3600.0 * self.done / wall if self.done and wall > 0 else None

    def eta_s(self) -> float | None:
        rate = self.rate_per_h()
        left = self.total - self.already - self.done
        return 3600.0 * left / rate if rate else None

    def text(self) -> str:
        rate, eta = self.rate_per_h(), self.eta_s()
        return (f"{self.label}: {self.already + self.done}/{self.total} runs, {self.failed} failed, "
                f"{'-' if rate is None else f'{rate:.3g}'} runs/h, elapsed {clock_text(self.clock() - self.start)}, "
                f"ETA {'-' if eta is None else clock_text(eta)}")

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += not ok
        self.refresh()

    def refresh(self) -> None:
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm
                self._bar = tqdm(total=self.total, initial=self.already, desc=self.label, file=self.stream,
                                 unit="run", leave=True, bar_format="{desc} {n_fmt}/{total_fmt} |{bar:16}| {postfix}")
            self._bar.n = self.already + self.done
            rate, eta = self.rate_per_h(), self.eta_s()
            self._bar.set_postfix_str(f"{self.failed} failed, {'-' if rate is None else f'{rate:.3g}'} runs/h, "
                                      f"ETA {'-' if eta is None else clock_text(eta)}", refresh=True)
        elif self.clock() - self._last >= self.period_s:
            self._last = self.clock()
            self.stream.write(self.text() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if not self.tty:
            self.stream.write(self.text() + "\n")
            self.stream.flush()
