"""The estimator's process noise ``Q`` over one propagation sub-step (flightsw/adcs/estimation/ekf.py).

Per axis, the continuous white noise acceleration model of the attitude and rate (Bar-Shalom, Li &
Kirubarajan 2001, "Estimation with Applications to Tracking and Navigation", Sec. 6.2.2)::

    Q = [[sigma_a^2 h + sigma_w^2 h^3/3, sigma_w^2 h^2/2], [sigma_w^2 h^2/2, sigma_w^2 h]]

and ``sigma^2 h`` on each optional state (its coupling into the rate, second order in ``h``, neglected).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from flightsw.adcs.estimation.state_layout import StateLayout

if TYPE_CHECKING:
    from flightsw.adcs.estimation.ekf_params import EkfParams

#: Distinct sub-step lengths kept (a few recur: the cycle's and the sample groups' steps).
CACHE_SIZE = 16


class ProcessNoise:
    """``Q`` per sub-step length ``h`` (s), kept per ``(h, sigma_a^2, sigma_w^2)`` as a read-only array;
    the rate random walk density ``sigma_w`` can be rescheduled (:meth:`set_rate_noise`)."""

    def __init__(self, p: EkfParams, layout: StateLayout) -> None:
        self._n = layout.size
        self._random_walks = layout.random_walks(p)
        sw2, sa2 = p.rate_random_walk_rad_s_sqrt_s ** 2, p.attitude_noise_rad_sqrt_s ** 2
        self._coeffs = (sa2, sw2)
        self._cache: dict[tuple, np.ndarray] = {}

    def set_rate_noise(self, rate_random_walk_rad_s_sqrt_s: float) -> None:
        """``sigma_w`` (rad/s/sqrt(s)) from the next :meth:`over` on; ValueError unless positive and finite."""
        sw = float(rate_random_walk_rad_s_sqrt_s)
        if not (math.isfinite(sw) and sw > 0):
            raise ValueError(f"rate_random_walk_rad_s_sqrt_s: expected a positive finite number, got {sw!r}")
        self._coeffs = (self._coeffs[0], sw * sw)

    def over(self, h: float) -> np.ndarray:
        """``Q`` over a sub-step ``h`` (s), the size of the error state (read only)."""
        sa2, sw2 = self._coeffs
        key = (h, sa2, sw2)
        qd = self._cache.get(key)
        if qd is not None:
            return qd
        qd = np.zeros((self._n, self._n))
        qaa, qaw, qww = sa2 * h + sw2 * h ** 3 / 3.0, 0.5 * sw2 * h * h, sw2 * h
        for i in range(3):
            qd[i, i] = qaa
            qd[i, i + 3] = qd[i + 3, i] = qaw
            qd[i + 3, i + 3] = qww
        for start, density in self._random_walks:
            for i in range(start, start + 3):
                qd[i, i] = density ** 2 * h
        qd.flags.writeable = False
        if len(self._cache) >= CACHE_SIZE:          # bounded
            self._cache.clear()
        self._cache[key] = qd
        return qd
