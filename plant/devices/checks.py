"""Argument checks shared by the sensor emulators: finite parameters (``finite``, bus/checks.py), and
the schedule of a sampled node (it acts on SYNC ticks with ``tick % period_ticks == phase_ticks``,
heartbeat every ``heartbeat_ticks``). Each raises ValueError naming the argument."""
from __future__ import annotations

import numpy as np

from bus.checks import finite

__all__ = ["finite", "check_schedule", "check_node"]


def check_schedule(period_ticks: int, phase_ticks: int, heartbeat_ticks: int) -> None:
    """ValueError naming the argument unless the three are integers with period >= 1,
    0 <= phase < period and heartbeat >= 1."""
    for name, v in (("period_ticks", period_ticks), ("phase_ticks", phase_ticks),
                    ("heartbeat_ticks", heartbeat_ticks)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name}: {v!r} must be an integer")
    if period_ticks < 1:
        raise ValueError(f"period_ticks: {period_ticks} must be >= 1")
    if not 0 <= phase_ticks < period_ticks:
        raise ValueError(f"phase_ticks: {phase_ticks} must be in [0, period_ticks={period_ticks})")
    if heartbeat_ticks < 1:
        raise ValueError(f"heartbeat_ticks: {heartbeat_ticks} must be >= 1")



def check_node(params, params_cls: type, rng, period_ticks: int, phase_ticks: int, heartbeat_ticks: int) -> None:
    """The arguments every sampled sensor node takes: its parameter class, its own numpy Generator
    (the only source of its randomness) and its schedule; ValueError naming what is wrong."""
    if not isinstance(params, params_cls):
        raise ValueError(f"params: expected {params_cls.__name__}, got {type(params).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: expected a numpy Generator, got {type(rng).__name__}")
    check_schedule(period_ticks, phase_ticks, heartbeat_ticks)
