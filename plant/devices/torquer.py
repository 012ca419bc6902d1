"""Magnetorquer driver with three coils: on-times on a 10 ms grid within a 1 s period.

The OBC sends MTQ_CMD (signed counts of 10 ms per coil, |n| <= 80, i.e. at most 80 % of the
period, docs/reference.md "Magnetic torquers"). At the first SYNC of each period the driver latches
the last command received during the previous period and switches each coil on at
sign(n) * max_dipole for |n| * 10 ms from the period start; the remaining window (at least
200 ms at the end of the period) is coil-free for the magnetometer. A command not renewed within a
period is not repeated (the coils stay off). Torque while on: m x B (applied by
plant/spacecraft.py, averaged over each dynamics step). An open coil (a fault) never conducts
and raises its STATUS bit in MTQ_TLM, which reports the on-times applied in the period just ended.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue
from bus.checks import is_finite_real
from bus.contract import HB_OPERATIONAL, HEARTBEAT_TICKS, MAGNETIC_PERIOD_S, MAX_ON_COUNTS, ON_TIME_LSB_S, TICK_S
from bus.transmitter import Transmitter, heartbeat_transmitter



@dataclass(frozen=True)
class TorquerParams:
    max_dipole_am2: float = 2.0            # assumed: the seed's example commands 2 A m^2
    period_s: float = MAGNETIC_PERIOD_S    # seed: magnetic control period (MTQ_CMD cycle)
    open_coil: tuple[bool, bool, bool] = (False, False, False)   # fault injection

    def __post_init__(self) -> None:
        if not is_finite_real(self.max_dipole_am2, 0.0, 100.0, lo_open=True):
            raise ValueError(f"torquer.max_dipole_am2: {self.max_dipole_am2!r}, expected 0 < m <= 100 A m^2")
        if not is_finite_real(self.period_s, MAGNETIC_PERIOD_S - 1e-9):
            raise ValueError(f"torquer.period_s: {self.period_s!r}, expected >= {MAGNETIC_PERIOD_S} s ({MAX_ON_COUNTS} "
                             f"steps of {ON_TIME_LSB_S * 1000:g} ms are 80 %)")
        if len(self.open_coil) != 3:
            raise ValueError(f"torquer.open_coil: expected three booleans, got {self.open_coil!r}")


class TorquerNode:
    """CAN node MTQ. ``dipole_sbc_am2(tick)`` is the coil dipole at a tick."""

    def __init__(self, catalogue: Catalogue, params: TorquerParams) -> None:
        self.name = "MTQ"
        self.p = params
        self.period_ticks = round(params.period_s / TICK_S)
        self.ticks_per_count = round(ON_TIME_LSB_S / TICK_S)
        if abs(self.ticks_per_count * TICK_S - ON_TIME_LSB_S) > 1e-12 or self.ticks_per_count < 1:
            raise ValueError(f"bus/adcs.dbc: the {TICK_S} s tick must divide the {ON_TIME_LSB_S} s on-time resolution")
        self._tlm = Transmitter(catalogue["MTQ_TLM"])
        self._hb = heartbeat_transmitter(catalogue["HB_MTQ"])
        self._tlm.spec.expect_payload("ON_X", "ON_Y", "ON_Z", "STATUS")
        self._cmd_fields = catalogue["MTQ_CMD"].getter("ON_X", "ON_Y", "ON_Z")
        self._pending: tuple[int, int, int] | None = None
        self.applied = (0, 0, 0)               # signed counts in the current period
        self.period_start = 0
        self._longest = 0
        self.commands = 0

    def subscriptions(self):
        return {"MTQ_CMD": self._on_command}

    def _on_command(self, fields: tuple) -> None:
        self._pending = self._cmd_fields(fields)
        self.commands += 1

    def on_sync(self, tick: int, send) -> None:
        if tick % self.period_ticks == 0:
            if tick > 0:
                status = sum(1 << i for i in range(3) if self.p.open_coil[i])
                send(self._tlm.frame(*self.applied, status))
            self.applied = tuple(0 if self.p.open_coil[i] else n
                                 for i, n in enumerate(self._pending or (0, 0, 0)))
            self._pending = None
            self.period_start = tick
            self._longest = max(abs(n) for n in self.applied)
        if tick % HEARTBEAT_TICKS == 0:
            send(self._hb.frame(HB_OPERATIONAL))

    def coils_on(self, tick: int) -> bool:
        """Whether a coil is on at ``tick`` or has just switched off (its dipole must be refreshed)."""
        if not self._longest:
            return False
        return tick - self.period_start <= self._longest * self.ticks_per_count

    def dipole_sbc_am2(self, tick: int) -> np.ndarray:
        """Coil dipole at ``tick`` (body frame, A m^2)."""
        k = (tick - self.period_start) // self.ticks_per_count
        m = self.p.max_dipole_am2
        return np.array([math.copysign(m, n) if k < abs(n) else 0.0 for n in self.applied])

    def mean_dipole_sbc_am2(self, tick: int, n_ticks: int) -> tuple[float, float, float]:
        """Mean coil dipole over ticks [tick, tick + n_ticks) of the current period (A m^2)."""
        if not any(self.applied):
            return (0.0, 0.0, 0.0)
        start = (tick - self.period_start)
        m = self.p.max_dipole_am2
        out = []
        for n in self.applied:
            on_end = abs(n) * self.ticks_per_count
            overlap = max(0, min(start + n_ticks, on_end) - start)
            out.append(math.copysign(m, n) * overlap / n_ticks if n else 0.0)
        return tuple(out)
