"""OBC driver of the magnetometer: MAG_DATA in, body field (nT) with validity, age and clean flag.

Frame to value (bus/adcs.dbc, BO_ 817): b_sbc_nt = [BX, BY, BZ] * LSB, LSB the DBC scale (5 nT),
VALID the sensor's own flag.  A sample counts as valid when VALID = 1 and the vector is finite, not
all zero and |b| <= ``max_field_nt`` (100,000 nT: twice the strongest field at the Earth's surface);
VALID = 0 frames and absurd ones are counted separately (``not_valid``, ``absurd``).

Timing (bus/host.py): the magnetometer samples on SYNC k and its frame reaches the OBC after the
OBC ran tick k, so the flight software first uses it at SYNC k+1.  The driver records
``arrival_tick = k + 1`` (the last SYNC it saw plus one) and ``sample_tick = arrival_tick - 1``.

Coil-free window: the torquers are on from the start of each magnetic period (tick % 200 == 0) for at
most 80 % of it, so a sample is *clean* when sample_tick % period_ticks >= window_start_ticks (the
last 200 ms of the 1 s period by default).  The latest clean valid sample is kept apart
(``clean_sample``) for the magnetic controller and the estimator.  ``stale()``: no MAG_DATA frame at all
for more than ``stale_ticks``; ``last_tick``: arrival tick of the last valid frame (FDIR).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue
from bus.checks import is_finite_real
from bus.contract import COIL_FREE_START_TICKS, MAGNETIC_PERIOD_TICKS, cycle_ticks
from flightsw.drivers.sampled_sensor import SampledSensorDriver

FRAME = "MAG_DATA"
NOISE_SIGMA_NT = 500.0              # seed: 0.5 uT per axis (1 sigma), for the estimator
MAX_FIELD_NT = 100_000.0            # absurd-value limit (assumed: 2x the largest surface field)
DEFAULT_STALE_TICKS = 3 * cycle_ticks(FRAME)   # three missed samples at 10 Hz (60)


def _int_param(name: str, value, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo \
            or (hi is not None and value > hi):
        raise ValueError(f"{name}: {value!r} must be an integer in [{lo}, {'inf' if hi is None else hi}]")
    return int(value)


def in_coil_free_window(sample_tick: int, period_ticks: int = MAGNETIC_PERIOD_TICKS,
                        window_start_ticks: int = COIL_FREE_START_TICKS) -> bool:
    """Whether a sample taken at ``sample_tick`` lies in the coil-free end of its magnetic period."""
    return sample_tick % period_ticks >= window_start_ticks


@dataclass(frozen=True)
class MagSample:
    b_sbc_nt: np.ndarray          # (3,) body field, nT
    sample_tick: int              # SYNC tick the sensor sampled on
    arrival_tick: int             # first SYNC tick the OBC could use it
    clean: bool                   # taken in the coil-free window


class MagnetometerDriver(SampledSensorDriver):
    """The OBC's view of the magnetometer (a bus node: ``subscriptions`` and ``on_sync``)."""

    name = "OBC magnetometer driver"
    FRAME = FRAME

    def __init__(self, catalogue: Catalogue, stale_ticks: int = DEFAULT_STALE_TICKS,
                 period_ticks: int = MAGNETIC_PERIOD_TICKS, window_start_ticks: int = COIL_FREE_START_TICKS,
                 max_field_nt: float = MAX_FIELD_NT, noise_sigma_nt: float = NOISE_SIGMA_NT) -> None:
        self.start_sampled(catalogue, stale_ticks, ("BX", "BY", "BZ"), unit="nT")
        self.period_ticks = _int_param("period_ticks", period_ticks, 1)
        self.window_start_ticks = _int_param("window_start_ticks", window_start_ticks, 0, self.period_ticks - 1)
        for pname, v in (("max_field_nt", max_field_nt), ("noise_sigma_nt", noise_sigma_nt)):
            if not is_finite_real(v, 0.0, lo_open=True):
                raise ValueError(f"{pname}: {v!r} must be a positive number of nT")
        self.max_field_nt = float(max_field_nt)
        self.noise_sigma_nt = float(noise_sigma_nt)
        self.sample: MagSample | None = None           # latest valid sample
        self.clean_sample: MagSample | None = None     # latest valid sample from the coil-free window
        self.not_valid = self.absurd = 0

    def _on_frame(self, fields: tuple) -> None:
        arrival = self.frame_arrived()
        if not self.flagged_valid(fields):
            self.not_valid += 1
            self.latest_valid = False
            return
        raw, values = self.measured(fields)
        b = np.array(values, dtype=float)
        norm = math.sqrt(float(b @ b))
        if not math.isfinite(norm) or norm == 0.0 or norm > self.max_field_nt:
            self.absurd += 1
            self.latest_valid = False
            return
        sample_tick = arrival - 1
        s = MagSample(b, sample_tick, arrival,
                      in_coil_free_window(sample_tick, self.period_ticks, self.window_start_ticks))
        self.accept(raw, s, arrival)
        if s.clean:
            self.clean_sample = s
        self.latest_valid = True


    # --- queries ------------------------------------------------------------------------------
    @property
    def b_sbc_nt(self) -> np.ndarray | None:
        """Latest valid body field (nT), or None."""
        return None if self.sample is None else self.sample.b_sbc_nt




    def clean(self, period_ticks: int | None = None, window_start_ticks: int | None = None) -> bool:
        """Whether the latest valid sample was taken in the coil-free window of its magnetic period
        (defaults: the driver's 200-tick period, window from tick 160)."""
        if self.sample is None:
            return False
        period = self.period_ticks if period_ticks is None else _int_param("period_ticks", period_ticks, 1)
        start = self.window_start_ticks if window_start_ticks is None else \
            _int_param("window_start_ticks", window_start_ticks, 0, period - 1)
        return in_coil_free_window(self.sample.sample_tick, period, start)
