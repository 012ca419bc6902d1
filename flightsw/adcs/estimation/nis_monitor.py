"""The estimator's consistency monitor (flightsw/adcs/estimation/ekf.py, "Health"): the mean
normalised innovation squared per vector over a sliding window, each value clipped at the gate
(gated vectors included), against its bound.  For a consistent filter the NIS of a unit vector is
chi-square with 2 degrees of freedom, mean 2 (Bar-Shalom, Li & Kirubarajan 2001, Sec. 5.4)."""
from __future__ import annotations

import math
from collections import deque


class NisMonitor:
    """The last ``window`` per-vector NIS values; :attr:`diverged` once ``min_samples`` of them are
    in and their mean exceeds ``mean_max``."""

    def __init__(self, window: int, min_samples: int, mean_max: float, gate_chi2: float) -> None:
        self._values: deque[float] = deque(maxlen=window)
        self._min_samples, self._mean_max = min_samples, mean_max
        self._clip = float(gate_chi2)               # math.inf: no gate, no clip

    def record(self, nis: float) -> None:
        """One vector's NIS, clipped at the gate (a non-finite one counts as the clip)."""
        self._values.append(min(nis, self._clip) if math.isfinite(nis) else self._clip)

    def clear(self) -> None:
        self._values.clear()

    @property
    def mean(self) -> float:
        """Mean over the window; NaN while empty."""
        return sum(self._values) / len(self._values) if self._values else math.nan

    @property
    def diverged(self) -> bool:
        return len(self._values) >= self._min_samples and self.mean > self._mean_max
