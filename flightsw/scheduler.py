"""Cyclic executive: rate groups driven by SYNC ticks (5 ms base), with slip detection.

A rate group runs every ``divider`` ticks at ``phase``; its tasks are called in order with the
tick. A task may be *spread*: it returns an iterator whose steps the scheduler runs one per tick,
from the release tick on, and every step still left on the group's ``deadline`` tick (``phase +
deadline_ticks``) at once, so its output is there by then whatever its length. That is how a
flight computer runs a slow task at low priority, pre-empted by the 5 ms tasks, with its output
due before a fixed tick (here the 1 Hz ADCS cycle: released at tick 190, due at 199). The steps
run on the same ticks in lockstep and in real time, so both give the same results.

Each group measures the wall time its work takes in a tick and counts a slip when that took
longer than one base tick (so it would have delayed the next SYNC's work on a real flight
computer), like F Prime's rate-group slips. Work per tick is bounded: tasks must not block.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterator

Task = Callable[[int], "Iterator[None] | None"]


@dataclass
class RateGroup:
    name: str
    divider: int
    phase: int = 0
    deadline_ticks: int = 0        # a spread task's last step runs by phase + deadline_ticks
    tasks: list[Task] = field(default_factory=list)
    runs: int = 0
    slips: int = 0
    max_run_s: float = 0.0
    pending: list[Iterator[None]] = field(default_factory=list)   # spread tasks not finished yet


class Scheduler:
    def __init__(self, tick_s: float, slip_budget_s: float | None = None) -> None:
        self.tick_s = tick_s
        self.slip_budget_s = tick_s if slip_budget_s is None else slip_budget_s
        self.groups: list[RateGroup] = []

    def add(self, name: str, rate_hz: float, phase: int = 0, deadline_ticks: int = 0) -> RateGroup:
        divider = round(1.0 / (rate_hz * self.tick_s))
        if divider < 1 or abs(divider * self.tick_s * rate_hz - 1.0) > 1e-9:
            raise ValueError(f"rate group {name}: {rate_hz} Hz is not a whole divider of the {self.tick_s} s tick")
        if not 0 <= phase < divider:
            raise ValueError(f"rate group {name}: phase {phase} must be in 0 .. {divider - 1}")
        if not 0 <= deadline_ticks < divider:
            raise ValueError(f"rate group {name}: deadline {deadline_ticks} ticks must be in 0 .. {divider - 1}")
        group = RateGroup(name, divider, phase, deadline_ticks)
        self.groups.append(group)
        return group

    def run(self, tick: int) -> None:
        for g in self.groups:
            offset = (tick - g.phase) % g.divider
            released = offset == 0
            if not (released or g.pending):
                continue
            start = time.perf_counter()
            if released:
                g.runs += 1
                for task in g.tasks:
                    steps = task(tick)
                    if steps is not None:
                        g.pending.append(iter(steps))
            due = offset >= g.deadline_ticks
            for steps in list(g.pending):
                for _ in steps:
                    if not due:
                        break
                else:
                    g.pending.remove(steps)
            took = time.perf_counter() - start
            if took > g.max_run_s:
                g.max_run_s = took
            if took > self.slip_budget_s:
                g.slips += 1

    def report(self) -> dict[str, dict[str, float]]:
        return {g.name: {"runs": g.runs, "slips": g.slips, "max_run_ms": round(g.max_run_s * 1e3, 3)}
                for g in self.groups}
