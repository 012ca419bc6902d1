"""What every fuzz target runs in: the catalogue, a scratch folder and the crash book.

A target is a function ``target(h: Harness, rng, n)`` that feeds ``n`` inputs, each through
``h.guarded`` (or counting ``h.ran`` itself); a crash is an exception other than the refusal the
target allows, or a ``Crash`` it raises for a broken property. The first MAX_CRASHES_KEPT crashes
keep their input (for replay), every one is counted.
"""
from __future__ import annotations

import tempfile
import traceback
from collections import Counter
from pathlib import Path
from typing import Callable

MAX_CRASHES_KEPT = 20


class Crash(Exception):
    """A broken property (as opposed to an exception the target raised itself)."""


class Harness:
    """The state the targets share: the DBC catalogue, a temporary folder, the crashes and counts."""

    def __init__(self, seed: int) -> None:
        from bus.catalogue import default_catalogue
        self.seed = seed
        self.cat = default_catalogue()
        self.ids = sorted(self.cat.by_id)
        self.specs = [self.cat.by_id[i] for i in self.ids]
        self.crashes: list[dict] = []
        self.counts: Counter = Counter()
        self.ran: Counter = Counter()            # inputs each target really ran
        self._tmp = tempfile.TemporaryDirectory(prefix="adcs-fuzz-")
        self.tmp = Path(self._tmp.name)

    def close(self) -> None:
        self._tmp.cleanup()

    def crash(self, target: str, exc: BaseException, data) -> None:
        self.counts[f"{target}_crashes"] += 1
        if len(self.crashes) < MAX_CRASHES_KEPT:
            tb = traceback.extract_tb(exc.__traceback__)
            where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "property"
            self.crashes.append({"target": target, "error": f"{type(exc).__name__}: {exc}"[:300], "at": where,
                                 "input": repr(data)[:2000]})

    def guarded(self, target: str, data, action: Callable[[], None], allowed: tuple = (), inputs: int = 1) -> None:
        self.ran[target] += inputs
        try:
            action()
        except allowed:
            pass
        except Exception as exc:       # the point of fuzzing: report it with its input, go on
            self.crash(target, exc, data)
