"""OBC driver of the fine sun sensor (-Y facet): FSS_DATA in, body Sun vector, incidence, sigma.

Frame to value (bus/adcs.dbc, BO_ 819): s = [SX, SY, SZ] * LSB (LSB the DBC scale, 1/30000), already
in body axes (the sensor applies its calibrated mounting), then s_sbc = s / |s|.  Valid when VALID = 1
and | |s| - 1 | <= ``max_norm_error`` (0.01; quantisation alone gives < 5e-5, so more means a bad
sensor) and the incidence is inside the FOV.

Incidence from the boresight b = [0, -1, 0]: beta = acos(b . s_sbc).  Accuracy estimate for the
estimator, the seed's bands (thesis Sec. 4.4.2): sigma = 0.1 deg for beta <= 40 deg, 0.3 deg <= 60 deg,
0.5 deg <= 90 deg, 1 sigma per transverse axis; past 90 deg the sample is invalid.

Timing as the magnetometer driver: sample_tick = arrival_tick - 1, arrival_tick = last SYNC seen + 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue
from flightsw.drivers.sampled_sensor import SampledSensorDriver

FRAME = "FSS_DATA"
BORESIGHT_SBC = (0.0, -1.0, 0.0)                       # seed: -Y facet
SIGMA_BANDS_DEG = ((40.0, 0.1), (60.0, 0.3), (90.0, 0.5))   # seed: (max incidence, 1-sigma)
MAX_NORM_ERROR = 0.01
DEFAULT_STALE_TICKS = 60                               # three missed samples at 10 Hz


def sigma_deg_for_incidence(beta_deg: float, bands=SIGMA_BANDS_DEG) -> float | None:
    """The band's 1-sigma (deg) for incidence ``beta_deg``, None past the last band edge."""
    for edge, sigma in bands:
        if beta_deg <= edge:
            return sigma
    return None


@dataclass(frozen=True)
class FssSample:
    sun_sbc: np.ndarray             # unit vector, body
    incidence_deg: float
    sigma_deg: float
    sample_tick: int
    arrival_tick: int

    @property
    def sigma_rad(self) -> float:
        return math.radians(self.sigma_deg)


class FssDriver(SampledSensorDriver):
    """The OBC's view of the fine sun sensor."""

    name = "OBC FSS driver"
    FRAME = FRAME

    def __init__(self, catalogue: Catalogue, stale_ticks: int = DEFAULT_STALE_TICKS,
                 boresight_sbc=BORESIGHT_SBC, sigma_bands_deg=SIGMA_BANDS_DEG,
                 max_norm_error: float = MAX_NORM_ERROR) -> None:
        self.start_sampled(catalogue, stale_ticks, ("SX", "SY", "SZ"))
        b = np.asarray(boresight_sbc, dtype=float)
        if b.shape != (3,) or not np.all(np.isfinite(b)) or not np.linalg.norm(b) > 0:
            raise ValueError(f"boresight_sbc: {boresight_sbc!r} must be a finite non-zero 3-vector")
        bands, previous = [], 0.0
        for k, band in enumerate(sigma_bands_deg):
            try:
                edge, sigma = (float(x) for x in band)
            except (TypeError, ValueError):
                raise ValueError(f"sigma_bands_deg[{k}]: {band!r} must be a pair (edge_deg, sigma_deg)") from None
            if not previous < edge <= 90.0 or not 0.0 < sigma < 10.0:
                raise ValueError(f"sigma_bands_deg[{k}]: {band!r} needs increasing edges in (0, 90] deg "
                                 f"and sigma in (0, 10) deg")
            bands.append((edge, sigma))
            previous = edge
        if not bands:
            raise ValueError("sigma_bands_deg: at least one (edge_deg, sigma_deg) band is needed")
        if isinstance(max_norm_error, bool) or not isinstance(max_norm_error, (int, float)) \
                or not 0.0 < max_norm_error < 1.0:
            raise ValueError(f"max_norm_error: {max_norm_error!r} must be in (0, 1)")
        self.boresight_sbc = b / np.linalg.norm(b)
        self.sigma_bands_deg = tuple(bands)
        self.max_norm_error = float(max_norm_error)
        self.sample: FssSample | None = None           # latest valid sample
        self.not_valid = self.rejected = 0

    def _on_frame(self, fields: tuple) -> None:
        arrival = self.frame_arrived()
        self.latest_valid = False
        if not self.flagged_valid(fields):
            self.not_valid += 1
            return
        raw, values = self.measured(fields)
        s = np.array(values, dtype=float)
        norm = math.sqrt(float(s @ s))
        if not abs(norm - 1.0) <= self.max_norm_error:
            self.rejected += 1
            return
        s /= norm
        c = float(self.boresight_sbc @ s)
        beta = math.degrees(math.acos(max(-1.0, min(1.0, c))))
        sigma = sigma_deg_for_incidence(beta, self.sigma_bands_deg)
        if sigma is None:
            self.rejected += 1
            return
        self.accept(raw, FssSample(s, beta, sigma, arrival - 1, arrival), arrival)
        self.latest_valid = True


    @property
    def sun_sbc(self) -> np.ndarray | None:
        return None if self.sample is None else self.sample.sun_sbc



