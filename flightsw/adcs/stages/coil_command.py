"""The one writer of the ADCS's torquer command (the MTQ_CMD on-times the torquer driver sends).

Once per 1 s magnetic period the magnetic control stage's dipole becomes signed 10 ms on-time
counts (flightsw/mtq/on_time.py: saturated as a whole vector, so m x B keeps its direction); a
dipole it cannot schedule (not finite) sends the coils off. In SAFE a pending TORQUER_TEST replaces
them for one period. The effective dipole of the counts sent is what the estimator counts as the
coils' known torque over the period.

A test (tests/flightsw/adcs/stages/test_one_writer.py) fails when any other flight module sends a
torquer command.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from flightsw.adcs.modes import SAFE
from flightsw.mtq.on_time import OnTimeCommand, OnTimeParams, dipole_to_on_times, effective_dipole


class CoilCommandOwner:
    def __init__(self, driver, on_time: OnTimeParams) -> None:
        self.driver, self.on_time = driver, on_time
        self.dipole_eff = np.zeros(3)                 # A m^2, of the counts last sent
        self._test: tuple[int, int, int] | None = None

    def request_test(self, counts: tuple[int, int, int]) -> None:
        """TORQUER_TEST: these counts instead of the control's in the next period sent in SAFE."""
        self._test = counts

    def send(self, dipole_am2: np.ndarray, mode: str) -> OnTimeCommand:
        """The next period's on-times for ``dipole_am2`` (A m^2, body), sent to the torquer driver."""
        try:
            on = dipole_to_on_times(dipole_am2, self.on_time)
        except ValueError:
            on = dipole_to_on_times(np.zeros(3), self.on_time)
        if self._test is not None and mode == SAFE:
            counts, self._test = self._test, None
            on = replace(on, counts=counts, effective_dipole_am2=effective_dipole(counts, self.on_time))
        self.driver.command(on.counts)
        self.dipole_eff = np.asarray(on.effective_dipole_am2)
        return on
