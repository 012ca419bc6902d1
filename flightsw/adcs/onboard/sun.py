"""Onboard Sun reference and eclipse prediction (ECI = J2000, as the rest of the onboard models).

Sun: The Astronomical Almanac, section C, low-precision formulas for the Sun (0.01 deg, 1950-2050),
n = JD_TT - 2451545.0 (days):

    L = 280.460 + 0.9856474 n            mean longitude, aberration included (deg)
    g = 357.528 + 0.9856003 n            mean anomaly (deg)
    lambda = L + 1.915 sin g + 0.020 sin 2g,   eps = 23.439 - 4e-7 n   (deg; ecliptic latitude 0)
    R = 1.00014 - 0.01671 cos g - 0.00014 cos 2g   (AU)
    r_MOD = R [cos lambda, cos eps sin lambda, sin eps sin lambda]   (mean equator and equinox of date)
    r_ECI = P^T r_MOD                   (IAU-1976 precession, flightsw/adcs/onboard/orbit.py)

Without the precession the vector would be 0.2 deg off J2000 in 2014.  ``direction_eci(t, r)``
gives the direction from the spacecraft, normalise(r_sun - r) (parallax up to 10 arcsec).

Eclipse (conical shadow, Montenbruck and Gill 2000, sec. 3.4.2).  Seen from the spacecraft:
Earth's angular radius b = asin(R_E / |r|), the Sun's a = asin(R_S / |r_sun - r|), and the angle c
between the Earth's centre and the Sun's centre, cos c = -r . (r_sun - r) / (|r| |r_sun - r|):
    c >= a + b  sunlit;   b - a < c < a + b  penumbra;   c <= b - a  umbra.
Decision used by the ADCS (momentum dumping runs in eclipse only): **eclipse = c < b - margin**,
i.e. the centre of the Sun's disc is behind the Earth's limb.  This is the plant's eclipse flag
(sunlit fraction below 0.5, plant/world/environment.py) to a fraction of a second, mid-way through
the ~10 s penumbra; ``margin_deg`` > 0 shrinks the eclipse for a conservative dump window
(0.063 deg of margin is about 1 s at 500 km).  Earth: a sphere of the WGS-84 equatorial radius.
``predict`` finds the next entry and exit by stepping ``step_s`` and bisecting to ``tol_s``.
The CSS driver's eclipse indication (flightsw/drivers/css.py) is the independent cross-check.

Accuracy against the plant (plant/world/sun.py, eclipse.py; tests/flightsw/adcs/test_onboard.py): Sun
direction within 0.005 arcsec (same almanac and precession); eclipse entry and exit within 0.04 s of
the plant's eclipse flag over 15 orbits (the bisection tolerance is 0.05 s).  The almanac itself is
good to 0.01 deg (36 arcsec).  Cost per call: ``direction_eci`` 3 us, ``eclipse`` 5 us given r (9 us
when it propagates the orbit itself), ``predict`` over 2 h 2 ms.
"""
from __future__ import annotations

import math

import numpy as np

from bus.checks import is_finite_real
from flightsw.adcs.onboard.orbit import DAYS_PER_CENTURY, OnboardOrbit, precession_matrix

DEG = math.pi / 180.0
AU_M = 149597870700.0                  # IAU 2012 Resolution B2
SUN_RADIUS_M = 6.957e8                 # IAU 2015 Resolution B3 nominal solar radius
EARTH_RADIUS_M = 6378137.0             # WGS-84 equatorial radius (spherical shadow)
# Astronomical Almanac low-precision Sun (deg, deg/day, AU)
MEAN_LONGITUDE = (280.460, 0.9856474)
MEAN_ANOMALY = (357.528, 0.9856003)
EQUATION_OF_CENTRE = (1.915, 0.020)
OBLIQUITY = (23.439, -0.0000004)
DISTANCE_AU = (1.00014, -0.01671, -0.00014)
SUNLIT, PENUMBRA, UMBRA = "sunlit", "penumbra", "umbra"
DEFAULT_PREDICT_STEP_S = 20.0          # shorter than the shortest eclipse of a LEO orbit
DEFAULT_PREDICT_TOL_S = 0.05


def sun_position_mod_m(n_days: float) -> np.ndarray:
    """Geocentric Sun (m), mean equator and equinox of date; n_days = JD_TT - 2451545.0."""
    g = (MEAN_ANOMALY[0] + MEAN_ANOMALY[1] * n_days) * DEG
    lam = (MEAN_LONGITUDE[0] + MEAN_LONGITUDE[1] * n_days
           + EQUATION_OF_CENTRE[0] * math.sin(g) + EQUATION_OF_CENTRE[1] * math.sin(2.0 * g)) * DEG
    eps = (OBLIQUITY[0] + OBLIQUITY[1] * n_days) * DEG
    r = (DISTANCE_AU[0] + DISTANCE_AU[1] * math.cos(g) + DISTANCE_AU[2] * math.cos(2.0 * g)) * AU_M
    sl = math.sin(lam)
    return np.array([r * math.cos(lam), r * math.cos(eps) * sl, r * math.sin(eps) * sl])


def shadow_angles(r_eci_m, r_sun_eci_m) -> tuple[float, float, float]:
    """(a, b, c) of the conical model (rad): Sun radius, Earth radius, Sun-Earth centre separation."""
    r = np.asarray(r_eci_m, dtype=float)
    d = np.asarray(r_sun_eci_m, dtype=float) - r
    rn, dn = math.sqrt(r @ r), math.sqrt(d @ d)
    a = math.asin(min(1.0, SUN_RADIUS_M / dn))
    b = math.asin(min(1.0, EARTH_RADIUS_M / rn))
    c = math.acos(max(-1.0, min(1.0, -float(r @ d) / (rn * dn))))
    return a, b, c


class OnboardSun:
    """Sun direction and eclipse on the OBC, on the times of an ``OnboardOrbit``."""

    def __init__(self, orbit: OnboardOrbit, margin_deg: float = 0.0) -> None:
        if not is_finite_real(margin_deg, -5.0, 5.0):
            raise ValueError(f"margin_deg: {margin_deg!r} must be a number of degrees in [-5, 5]")
        self.orbit = orbit
        self.margin_rad = float(margin_deg) * DEG
        self._window: int | None = None
        self._pt = np.eye(3)

    def _mod_to_eci(self, t_s: float) -> np.ndarray:
        """P^T, held per orbit frame window (precession: 0.14 arcsec per day)."""
        hold = self.orbit.frame_hold_s
        w = math.floor(t_s / hold)
        if w != self._window:
            self._pt = precession_matrix(self.orbit.tt_centuries((w + 0.5) * hold)).T
            self._window = w
        return self._pt

    def position_eci_m(self, t_s: float) -> np.ndarray:
        """Geocentric Sun position (m) in ECI at onboard time t_s."""
        n_days = self.orbit.tt_centuries(t_s) * DAYS_PER_CENTURY
        return self._mod_to_eci(t_s) @ sun_position_mod_m(n_days)

    def direction_eci(self, t_s: float, r_eci_m=None) -> np.ndarray:
        """Unit Sun vector in ECI: geocentric, or from the spacecraft at r_eci_m (m) if given."""
        s = self.position_eci_m(t_s)
        if r_eci_m is not None:
            s = s - np.asarray(r_eci_m, dtype=float)
        return s / math.sqrt(s @ s)

    def shadow(self, t_s: float, r_eci_m=None) -> str:
        """SUNLIT, PENUMBRA or UMBRA (conical model); r_eci_m defaults to the onboard orbit."""
        r = self.orbit.eci(t_s)[0] if r_eci_m is None else r_eci_m
        a, b, c = shadow_angles(r, self.position_eci_m(t_s))
        return SUNLIT if c >= a + b else UMBRA if c <= b - a else PENUMBRA

    def eclipse(self, t_s: float, r_eci_m=None) -> bool:
        """The dump decision: the Sun's centre is behind the Earth's limb (c < b - margin)."""
        r = self.orbit.eci(t_s)[0] if r_eci_m is None else r_eci_m
        _, b, c = shadow_angles(r, self.position_eci_m(t_s))
        return c < b - self.margin_rad

    def _edge(self, t0: float, t1: float, state0: bool, tol_s: float) -> float:
        while t1 - t0 > tol_s:
            tm = 0.5 * (t0 + t1)
            if self.eclipse(tm) == state0:
                t0 = tm
            else:
                t1 = tm
        return 0.5 * (t0 + t1)

    def predict(self, t_s: float, horizon_s: float = 7200.0, step_s: float = DEFAULT_PREDICT_STEP_S,
                tol_s: float = DEFAULT_PREDICT_TOL_S) -> tuple[float | None, float | None]:
        """Next eclipse (entry_s, exit_s) after t_s within horizon_s; entry is None if in eclipse
        at t_s, either is None when not found.  Cost: horizon/step + 2 log2(step/tol) evaluations."""
        for name, v in (("horizon_s", horizon_s), ("step_s", step_s), ("tol_s", tol_s)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0.0:
                raise ValueError(f"{name}: {v!r} must be a positive number of seconds")
        entry = exit_ = None
        state = self.eclipse(t_s)
        t, end = t_s, t_s + horizon_s
        while t < end and exit_ is None:
            t_next = min(t + step_s, end)
            s_next = self.eclipse(t_next)
            if s_next != state:
                edge = self._edge(t, t_next, state, tol_s)
                if s_next:
                    entry = edge
                else:
                    exit_ = edge
                state = s_next
            t = t_next
        return entry, exit_
