"""Magnetorquer on-time scheduling: commanded dipole (A m^2) to the signed 10 ms counts of MTQ_CMD.

The torquer model (thesis Sec. 4.5.1, docs/reference.md "Magnetic torquers", seed)
    A coil driven at its full dipole ``m_max`` for an on-time ``t_on`` within a magnetic control period
    ``T`` acts, over the period, like the constant dipole ``m_max * t_on / T`` ("2 A m^2 commanded for
    900 ms of a 1 s period acts as 1.8 A m^2 for the whole second").  On-times are quantised to
    ``lsb = 10 ms`` and limited to 80 % of the period (80 steps at T = 1 s); the remaining 20 % is the
    magnetometer's measurement window.

Counts (what the MTQ_CMD frame carries, bus/adcs.dbc: ON_X/ON_Y/ON_Z signed, 10 ms per count,
range +-800 ms), per axis::

    x = m / m_max * N                  N = T / lsb steps per period (100 at 1 s)
    s = min(1, n_max / max_i |x_i|)    n_max = floor(0.8 N) = 80
    n = round_half_away(s * x)         nearest integer, ties (exact halves) away from zero
    m_eff = m_max * n / N              the dipole the plant applies, averaged over the period

Saturation scales the *whole* vector by the same factor ``s`` before rounding, so the applied dipole
keeps the commanded direction (and m x B its direction); only rounding (at most half a count per
axis, i.e. at most asin(sqrt(3)/2 / n_max) = 0.62 deg off when saturated) bends it.  Clipping each
axis separately would turn the torque instead.

Execution in the plant (plant/devices/torquer.py): every coil switches on at the period start with
sign(n) * m_max and stays on for |n| * lsb, so the interval [n_max * lsb, T) = [0.8 s, 1.0 s) is free
of coil fields whatever the command; :func:`in_clean_window` tells whether a magnetometer sample time
(offset from the period start) falls in it, :func:`coils_on` which coils conduct at an offset.

Non-finite commands: :func:`dipole_to_on_times` raises ValueError (a NaN dipole means an upstream law
or estimate has failed; the caller -- the mode/FDIR logic -- catches it and commands zero on-time, which
is also what the torquer does by itself when no command arrives in a period).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bus.contract import MAGNETIC_PERIOD_S, MAX_ON_COUNTS, ON_TIME_LSB_MS, ON_TIME_LSB_S
from flightsw.checks import check_positive, check_vector3

#: MTQ_CMD signal range (bus/adcs.dbc: -800..800 ms at 10 ms per count; bus/contract.py).
FRAME_MAX_COUNTS = MAX_ON_COUNTS


@dataclass(frozen=True)
class OnTimeParams:
    """Torquer scheduling parameters (the flight-side copy of the torquer's data sheet).

    ``max_dipole_am2``   full coil dipole, A m^2 [assumed, 2 A m^2: the seed's example; must match the
                         plant's ``TorquerParams.max_dipole_am2``]
    ``period_s``         magnetic control period, s [seed: 1 s]
    ``lsb_s``            on-time resolution, s [seed: 10 ms]
    ``max_on_fraction``  largest on-time as a fraction of the period [seed: 0.8]
    """

    max_dipole_am2: float = 2.0
    period_s: float = MAGNETIC_PERIOD_S
    lsb_s: float = ON_TIME_LSB_S
    max_on_fraction: float = MAX_ON_COUNTS * ON_TIME_LSB_MS / (MAGNETIC_PERIOD_S * 1000.0)   # 0.8

    def __post_init__(self) -> None:
        check_positive("max_dipole_am2", self.max_dipole_am2)
        check_positive("period_s", self.period_s)
        check_positive("lsb_s", self.lsb_s)
        f = check_positive("max_on_fraction", self.max_on_fraction)
        if f >= 1.0:
            raise ValueError(f"max_on_fraction: {f!r}, expected < 1 (the magnetometer needs a coil-free window)")
        steps = self.period_s / self.lsb_s
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ValueError(f"period_s: {self.period_s!r} is not a whole number of lsb_s = {self.lsb_s!r}")
        n_max = self.max_counts
        if not 1 <= n_max <= FRAME_MAX_COUNTS:
            raise ValueError(f"max_on_fraction: gives {n_max} counts, expected 1..{FRAME_MAX_COUNTS} "
                             "(the MTQ_CMD range)")

    @property
    def steps_per_period(self) -> int:
        """``N = T / lsb`` (100 at the defaults)."""
        return int(round(self.period_s / self.lsb_s))

    @property
    def max_counts(self) -> int:
        """``n_max = floor(max_on_fraction * N)`` (80 at the defaults)."""
        return int(math.floor(self.max_on_fraction * self.steps_per_period + 1e-9))

    @property
    def max_effective_dipole_am2(self) -> float:
        """Largest dipole per axis averaged over the period, ``m_max n_max / N`` (1.6 A m^2)."""
        return self.max_dipole_am2 * self.max_counts / self.steps_per_period

    @property
    def clean_window_start_s(self) -> float:
        """Start of the always coil-free window, ``n_max * lsb`` (0.8 s); it ends at the period end."""
        return self.max_counts * self.lsb_s


@dataclass(frozen=True)
class OnTimeCommand:
    """One period's torquer command.

    ``counts``                 signed on-time counts of 10 ms per axis (MTQ_CMD ON_X/ON_Y/ON_Z raw)
    ``effective_dipole_am2``   the period-averaged dipole those counts apply (what the plant sees)
    ``scale``                  the factor the commanded vector was multiplied by (1.0 unless saturated)
    ``saturated``              True when some axis asked for more than ``max_counts``
    """

    counts: tuple[int, int, int]
    effective_dipole_am2: tuple[float, float, float]
    scale: float
    saturated: bool


def round_half_away(x: float) -> int:
    """Nearest integer, exact halves away from zero (0.5 -> 1, -2.5 -> -3; not banker's rounding).

    The fraction ``|x| - floor(|x|)`` is exact in binary floating point, so the tie test is exact
    (``floor(|x| + 0.5)`` would round 0.49999999999999994 up, since the sum rounds to 1.0).
    """
    a = abs(x)
    n = math.floor(a)
    if a - n >= 0.5:
        n += 1
    return int(math.copysign(n, x))


def dipole_to_on_times(dipole_sbc_am2: Sequence[float], params: OnTimeParams = OnTimeParams()) -> OnTimeCommand:
    """Commanded dipole (body frame, A m^2, meant as the period average) to signed on-time counts.

    See the module docstring for the equations.  Raises ValueError for a non-finite or wrongly
    shaped command.
    """
    m = check_vector3("dipole_sbc_am2", dipole_sbc_am2)
    n_steps = params.steps_per_period
    n_max = params.max_counts
    x = [float(v) / params.max_dipole_am2 * n_steps for v in m]
    peak = max(abs(v) for v in x)
    scale = n_max / peak if peak > n_max else 1.0
    counts = tuple(max(-n_max, min(n_max, round_half_away(v * scale))) for v in x)
    eff = tuple(params.max_dipole_am2 * n / n_steps for n in counts)
    return OnTimeCommand(counts=counts, effective_dipole_am2=eff, scale=scale, saturated=peak > n_max)  # type: ignore[arg-type]


def effective_dipole(counts: Sequence[int], params: OnTimeParams = OnTimeParams()) -> np.ndarray:
    """Period-averaged dipole of signed counts, ``m_max * n / N`` (A m^2, body frame).

    Accepts any whole count the coil could physically be on for (|n| <= N, the whole period), so the
    seed's example evaluates directly: 90 counts of a 2 A m^2 coil in a 1 s period are 1.8 A m^2
    (the scheduler itself never emits more than ``max_counts``).
    """
    if len(counts) != 3:
        raise ValueError(f"counts: expected three integers, got {counts!r}")
    out = []
    for n in counts:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ValueError(f"counts: expected integers, got {counts!r}")
        if abs(int(n)) > params.steps_per_period:
            raise ValueError(f"counts: |{n}| exceeds the {params.steps_per_period} steps of a period")
        out.append(params.max_dipole_am2 * int(n) / params.steps_per_period)
    return np.array(out)


def _offset(t_offset_s: float, params: OnTimeParams) -> float:
    try:
        t = float(t_offset_s)
    except (TypeError, ValueError):
        raise ValueError(f"t_offset_s: expected a number in [0, {params.period_s}), got {t_offset_s!r}") from None
    if not (math.isfinite(t) and 0.0 <= t < params.period_s):
        raise ValueError(f"t_offset_s: {t_offset_s!r}, expected an offset in [0, {params.period_s}) s "
                         "from the period start")
    return t


def in_clean_window(t_offset_s: float, params: OnTimeParams = OnTimeParams()) -> bool:
    """Whether a sample at ``t_offset_s`` after the period start is coil-free for any command.

    True on [n_max * lsb, T) = [0.8 s, 1.0 s); ValueError outside [0, T).
    """
    return _offset(t_offset_s, params) >= params.clean_window_start_s - 1e-12


def coils_on(t_offset_s: float, counts: Sequence[int],
             params: OnTimeParams = OnTimeParams()) -> tuple[bool, bool, bool]:
    """Which coils conduct at ``t_offset_s``: coil i is on on [0, |n_i| * lsb) from the period start."""
    t = _offset(t_offset_s, params)
    effective_dipole(counts, params)       # validates the counts
    return tuple(t < abs(int(n)) * params.lsb_s - 1e-12 for n in counts)  # type: ignore[return-value]
