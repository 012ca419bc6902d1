"""Records for the stage tests: inputs and decisions as the earlier stages would hand them on."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flightsw.adcs.stages.records import CycleInputs, ModeDecision


def inputs(rpm=(100.0, -200.0, 300.0), tick=190, reporting=True, mag=None, h_w=(0.0, 0.0, 0.0), meas=()):
    return CycleInputs(tick=tick, t=tick * 0.005, orbit=None, w_speed=np.zeros(3),
                       rpm=dict(zip("XYZ", rpm)), h_w=np.asarray(h_w, dtype=float), meas=list(meas), silent=set(),
                       friction={}, frozen=set(), sensor_ok={}, open_coils=(False,) * 3, fss_valid=False, mag=mag,
                       wheels_reporting=reporting)


def decision(mode="SAFE", estimate=True, entered_safe=False, dump=False, rate=None):
    q = np.array([0.0, 0.0, 0.0, 1.0]) if estimate else None
    return ModeDecision(mode, q, np.zeros(3) if estimate else None, rate, dump, entered_safe)


class Recorder:
    """A driver that keeps what it is told: wheel ``set`` calls and torquer ``command`` calls."""

    def __init__(self) -> None:
        self.sets: list[tuple[str, str, float]] = []
        self.commands: list[tuple[int, int, int]] = []

    def set(self, axis: str, mode: str, value: float) -> None:
        self.sets.append((axis, mode, value))

    def command(self, counts) -> None:
        self.commands.append(tuple(counts))


@pytest.fixture
def recorder():
    return Recorder()



@pytest.fixture
def rec():
    """``rec.inputs(...)``, ``rec.decision(...)``: records to hand a stage."""
    return SimpleNamespace(inputs=inputs, decision=decision)
