"""OBC driver of the coarse sun sensor: CSS_DATA in, coarse body Sun vector, validity, eclipse flag.

Frame to value (bus/adcs.dbc, BO_ 818): six readings I = raw * LSB (LSB the DBC scale, 1/255 of the
full-sun normal-incidence signal) for the +X, -X, +Y, -Y, +Z, -Z facets.  Standard reconstruction with
one diode per facet and cosine response:

    s_sbc = normalise([I_PX - I_MX, I_PY - I_MY, I_PZ - I_MZ])

(max error about 9 deg, docs/reference.md "Sensors").  Valid when VALID = 1, sum(I) >= ``min_sum`` and
the difference vector is not zero.  In full Sun sum(I) = |s_x| + |s_y| + |s_z| in [1, sqrt 3] (plus
noise), so the default 0.5 (assumed) also rejects deep penumbra.  ``eclipse``: the latest frame is
fresh and sum(I) < min_sum (the plant sends zeros with VALID = 0 in umbra): the sensor sees no Sun,
the independent cross-check of the onboard eclipse model (flightsw/adcs/onboard/sun.py).
``sigma_rad``: 1-sigma error per transverse axis for the estimator, 9 deg / 3.44 = 2.6 deg (the
9 deg maximum taken as the 99.73rd percentile of a Rayleigh angle, as the plant's CSS model does).

Timing as the magnetometer driver: sample_tick = arrival_tick - 1, arrival_tick = last SYNC seen + 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue
from flightsw.drivers.sampled_sensor import SampledSensorDriver

FRAME = "CSS_DATA"
READINGS = ("I_PX", "I_MX", "I_PY", "I_MY", "I_PZ", "I_MZ")
MIN_SUM = 0.5                       # assumed: half the smallest full-Sun reading sum
SIGMA_DEG = 9.0 / 3.44              # derived from the seed's 9 deg maximum (see docstring)
DEFAULT_STALE_TICKS = 60            # three missed samples at 10 Hz


@dataclass(frozen=True)
class CssSample:
    readings: tuple[float, ...]     # six fractions of full scale, DBC order
    sun_sbc: np.ndarray | None      # unit vector, None when invalid
    valid: bool
    reading_sum: float
    sample_tick: int
    arrival_tick: int


class CssDriver(SampledSensorDriver):
    """The OBC's view of the coarse sun sensor."""

    name = "OBC CSS driver"
    FRAME = FRAME

    def __init__(self, catalogue: Catalogue, stale_ticks: int = DEFAULT_STALE_TICKS, min_sum: float = MIN_SUM,
                 sigma_deg: float = SIGMA_DEG) -> None:
        self.start_sampled(catalogue, stale_ticks, READINGS)
        if isinstance(min_sum, bool) or not isinstance(min_sum, (int, float)) or not 0.0 < min_sum <= 6.0:
            raise ValueError(f"min_sum: {min_sum!r} must be a reading sum in (0, 6]")
        if isinstance(sigma_deg, bool) or not isinstance(sigma_deg, (int, float)) or not 0.0 < sigma_deg < 90.0:
            raise ValueError(f"sigma_deg: {sigma_deg!r} must be an angle in (0, 90) deg")
        self.min_sum = float(min_sum)
        self.sigma_rad = math.radians(sigma_deg)
        self.latest: CssSample | None = None           # latest frame, valid or not
        self.sample: CssSample | None = None           # latest valid sample
        self.not_valid = self.dark = 0

    def _on_frame(self, fields: tuple) -> None:
        arrival = self.frame_arrived()
        raw, values = self.measured(fields)
        i = tuple(values)
        total = sum(i)
        d = np.array([i[0] - i[1], i[2] - i[3], i[4] - i[5]])
        norm = math.sqrt(float(d @ d))
        flag = self.flagged_valid(fields)
        ok = flag and total >= self.min_sum and norm > 0.0
        if not flag:
            self.not_valid += 1
        elif not ok:
            self.dark += 1
        s = CssSample(i, d / norm if ok else None, ok, total, arrival - 1, arrival)
        self.latest = s
        if ok:
            self.accept(raw, s, arrival)


    @property
    def sun_sbc(self) -> np.ndarray | None:
        """Latest valid coarse Sun vector (unit, body), or None."""
        return None if self.sample is None else self.sample.sun_sbc


    @property
    def valid(self) -> bool:
        return self.latest is not None and self.latest.valid and not self.stale()

    @property
    def eclipse(self) -> bool:
        """The sensor sees no Sun: fresh frame with reading sum below ``min_sum``."""
        return self.latest is not None and not self.stale() and self.latest.reading_sum < self.min_sum

