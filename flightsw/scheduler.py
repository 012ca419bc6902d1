"""Cyclic executive: rate groups driven by SYNC ticks (5 ms base), with slip detection.

A rate group runs every ``divider`` ticks at ``phase``; its tasks are called in order with the
tick. A task may be *spread*: it returns an iterator whose steps the scheduler runs one per tick,
from the release tick on, and every step still left on the group's ``deadline`` tick (``phase +
deadline_ticks``) at once, so its output is there by then whatever its length. That is how a
flight computer runs a slow task at low priority, pre-empted by the 5 ms tasks, with its output
due before a fixed tick (here the 1 Hz ADCS cycle: released at tick 190, due at 199). The steps
run on the same ticks in lockstep and in real time, so both give the same results.

Slips are counted in simulated time (``slips``, what a lockstep run can tell): a release whose
work was not finished by its deadline tick (``phase + deadline_ticks``; the release tick itself for
a task that is not spread), because SYNC ticks were missed, so the scheduler ran that tick late or
skipped a release altogether. Overdue steps run at once when the scheduler next runs. The wall
clock's figures (F Prime's rate-group slips: the work of one tick took longer than one base tick,
so on a real flight computer it would have delayed the next SYNC's work; and the longest such work)
mean something only when SYNC is paced by the wall clock: ``report(wall_clock=True)`` adds them as
``wall_slips`` and ``max_run_ms``. Work per tick is bounded: tasks must not block.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterator

from bus.contract import TICK_S

Task = Callable[[int], "Iterator[None] | None"]


@dataclass
class RateGroup:
    name: str
    divider: int
    phase: int = 0
    deadline_ticks: int = 0        # a spread task's last step runs by phase + deadline_ticks
    tasks: list[Task] = field(default_factory=list)
    runs: int = 0
    slips: int = 0                 # simulated time: releases not finished by their deadline tick
    wall_slips: int = 0            # wall clock: ticks whose work took longer than the slip budget
    max_run_s: float = 0.0
    pending: list[Iterator[None]] = field(default_factory=list)   # spread tasks not finished yet
    due_tick: int = -1             # the deadline tick of the pending work
    last_tick: int | None = None   # the tick the scheduler last ran


class Scheduler:
    def __init__(self, slip_budget_s: float | None = None) -> None:
        """Rate groups on bus/contract.py's tick; ``slip_budget_s``: default one tick."""
        self.slip_budget_s = TICK_S if slip_budget_s is None else slip_budget_s
        self.groups: list[RateGroup] = []

    def add(self, name: str, rate_hz: float, phase: int = 0, deadline_ticks: int = 0) -> RateGroup:
        divider = round(1.0 / (rate_hz * TICK_S))
        if divider < 1 or abs(divider * TICK_S * rate_hz - 1.0) > 1e-9:
            raise ValueError(f"rate group {name}: {rate_hz} Hz is not a whole divider of the {TICK_S} s tick")
        if not 0 <= phase < divider:
            raise ValueError(f"rate group {name}: phase {phase} must be in 0 .. {divider - 1}")
        if not 0 <= deadline_ticks < divider:
            raise ValueError(f"rate group {name}: deadline {deadline_ticks} ticks must be in 0 .. {divider - 1}")
        group = RateGroup(name, divider, phase, deadline_ticks)
        self.groups.append(group)
        return group

    def run(self, tick: int) -> None:
        for g in self.groups:
            if g.last_tick is not None and tick > g.last_tick + 1:      # SYNC ticks missed
                g.slips += _releases_between(g, g.last_tick + 1, tick - 1)
            g.last_tick = tick
            offset = (tick - g.phase) % g.divider
            released = offset == 0
            if not (released or g.pending):
                continue
            start = time.perf_counter()
            if g.pending and tick > g.due_tick:         # its deadline tick was missed: finish it now
                g.slips += 1
                for steps in g.pending:
                    for _ in steps:
                        pass
                g.pending.clear()
            if released:
                g.runs += 1
                g.due_tick = tick + g.deadline_ticks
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
                g.wall_slips += 1

    def report(self, wall_clock: bool) -> dict[str, dict[str, float]]:
        """Per group: runs and (simulated-time) slips; with ``wall_clock`` (SYNC paced by the wall clock)
        also the wall-clock slips and the longest tick's work, ms."""
        return {g.name: {"runs": g.runs, "slips": g.slips,
                         **({"wall_slips": g.wall_slips, "max_run_ms": round(g.max_run_s * 1e3, 3)} if wall_clock else {})}
                for g in self.groups}


def _releases_between(g: RateGroup, first: int, last: int) -> int:
    """Release ticks of ``g`` in first .. last (ticks the scheduler never ran: releases skipped)."""
    return (last - g.phase) // g.divider - (first - 1 - g.phase) // g.divider
