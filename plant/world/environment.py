"""The plant's world: one call gives orbit, frames, Sun, shadow, field and density at a time t_s.

``World(...).snapshot(t_s)`` returns a ``WorldState``.  Frames: ECI is the mean equator and equinox
of J2000.0 (IAU-1976/1980 from SGP4's TEME; see ``plant.world.frames``), ECEF is the GMST-rotated
TEME (polar motion neglected), ORC is z = nadir, y = -orbit normal, x = y x z.

Speed.  ``snapshot`` is written with ``math`` on floats, not small numpy operations:
  * SGP4 is called directly (sgp4's C++ extension, < 1 us);
  * TEME->ECI and MOD->ECI matrices are evaluated once per 600 s window at its centre and held
    (precession and nutation move them by < 5e-6 arcsec/s, so the error is < 0.002 arcsec);
  * the field comes from ``FieldCache`` (cubic Hermite, < 0.001 nT error at a 10 s step);
  * Sun (low-precision almanac), conical shadow, geodetic height and density are closed-form.
Measured on this machine (2 shared cores): 14.5 us per snapshot once the field cache is filled;
one orbit at 10 Hz (56,710 snapshots) from a cold start, field cache included, takes 1.1 s (0.3 s at
1 Hz), i.e. 5,000x real time for the world part.  The cache costs 0.33 ms per field node (0.23 s per
orbit at 10 s), computed lazily 600 s at a time or up front with ``precompute`` (use that for
real-time runs, where a 20 ms chunk computation inside a tick would be an overrun).

``eclipse`` is True when ``sunlit_fraction < eclipse_threshold``.  The default threshold 0.5 puts the
eclipse boundary where the centre of the Sun's disc crosses the Earth's limb, i.e. within a second of
the cylindrical shadow that simple on-board models use, in the middle of the ~10 s penumbra; set it to
1.0 to count any penumbra as eclipse, or to a tiny value (1e-9) for umbra only.  Devices that need
the light level (sun sensors) should use ``sunlit_fraction`` itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime

import numpy as np
from sgp4.api import SGP4_ERRORS

from bus.checks import is_finite_real
from plant.world import frames
from plant.world.atmosphere import density_kg_m3
from plant.world.eclipse import sunlit_fraction_xyz
from plant.world.field import IGRF_FIRST_YEAR, IGRF_LAST_YEAR, FieldCache
from plant.world.orbit import KM_TO_M, Orbit, PropagationError
from plant.world.sun import sun_position_mod_m_scalar
from plant.world.timescale import (DAYS_PER_JULIAN_CENTURY, JD_J2000, SECONDS_PER_DAY, TT_MINUS_TAI_S,
                                   decimal_year, tai_minus_utc_s)
from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2, parse_tle

FRAME_WINDOW_S = 600.0                # TEME->ECI and MOD->ECI matrices are held this long
DEFAULT_ECLIPSE_THRESHOLD = 0.5       # sunlit fraction below which ``eclipse`` is True
DEFAULT_FIELD_STEP_S = 10.0
_REAL_TYPES = (int, float, np.integer, np.floating)


def _times(m: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float]:
    """A 3x3 matrix given row-major as 9 numbers (``m``) times [x, y, z]."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    return (m00 * x + m01 * y + m02 * z, m10 * x + m11 * y + m12 * z, m20 * x + m21 * y + m22 * z)


@dataclass(slots=True)
class WorldState:
    """The world at one instant.  Treat as read-only (its arrays are); it may be shared."""

    t_s: float                     # seconds since the scenario start
    r_eci_m: np.ndarray            # (3,) position, ECI (J2000 mean equator and equinox), m
    v_eci_m_s: np.ndarray          # (3,) velocity, ECI, m/s
    r_ecef_m: np.ndarray           # (3,) position, ECEF (PEF), m
    lat_deg: float                 # WGS-84 geodetic latitude
    lon_deg: float                 # east longitude, (-180, 180]
    alt_m: float                   # height above the WGS-84 ellipsoid
    dcm_eci_to_orc: np.ndarray     # (3,3) A with v_orc = A v_eci (rows: ORC axes in ECI)
    orbit_rate_rad_s: float        # |r x v| / |r|^2
    sun_eci: np.ndarray            # (3,) unit vector from the spacecraft to the Sun, ECI
    sun_distance_m: float          # spacecraft to Sun distance
    sunlit_fraction: float         # 0 (umbra) .. 1 (full Sun), conical shadow model
    eclipse: bool                  # sunlit_fraction < World.eclipse_threshold
    b_eci_nt: np.ndarray           # (3,) IGRF-13 field, ECI, nT
    b_orc_nt: np.ndarray           # (3,) the same in ORC, nT
    density_kg_m3: float           # exponential-model atmospheric density


def _readonly(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.flags.writeable = False
    return a


class World:
    """Orbit and environment models behind the plant.

    Parameters (each checked; a bad one raises ValueError naming it):
      tle_line1, tle_line2  the two-line element set (default: the reference orbit's TLE);
      start_utc             scenario start, datetime or ISO 8601 string (default: the TLE epoch);
      field_step_s          node spacing of the field cache, (0, 120] s (default 10 s);
      dut1_s                UT1 - UTC, |dut1_s| < 0.9 s (default 0);
      eclipse_threshold     sunlit fraction below which ``eclipse`` is True, (0, 1] (default 0.5).
    """

    def __init__(self, tle_line1: str = REFERENCE_TLE_LINE1, tle_line2: str = REFERENCE_TLE_LINE2,
                 start_utc: datetime | str | None = None, field_step_s: float = DEFAULT_FIELD_STEP_S,
                 dut1_s: float = 0.0, eclipse_threshold: float = DEFAULT_ECLIPSE_THRESHOLD):
        self.orbit = Orbit(parse_tle(tle_line1, tle_line2), start_utc=start_utc, dut1_s=dut1_s)
        self.field = FieldCache(self.orbit, field_step_s)
        year = decimal_year(self.orbit.jd0 + self.orbit.fr0)
        if not IGRF_FIRST_YEAR <= year < IGRF_LAST_YEAR:
            raise ValueError(f"start_utc: {self.orbit.start_utc.isoformat()} is outside IGRF-13 in pyIGRF 0.3.3 "
                             f"({IGRF_FIRST_YEAR:.0f}.0 to {IGRF_LAST_YEAR:.0f}.0)")
        if not (isinstance(eclipse_threshold, _REAL_TYPES) and 0.0 < eclipse_threshold <= 1.0):
            raise ValueError(f"eclipse_threshold: {eclipse_threshold!r} must be a sunlit fraction in (0, 1]")
        self.eclipse_threshold = float(eclipse_threshold)
        self.start_utc = self.orbit.start_utc
        self._sat = self.orbit.satrec
        self._jd0 = self.orbit.jd0
        self._fr0 = self.orbit.fr0
        self._dut1_day = self.orbit.dut1_s / SECONDS_PER_DAY
        self._window = None
        self._m_teme = None
        self._m_mod = None
        self._tt_minus_utc_day = 0.0
        self._last_t = None
        self._last = None

    @property
    def period_s(self) -> float:
        """Orbit period from the TLE's (Kozai) mean motion, s."""
        return self.orbit.period_s

    def precompute(self, duration_s: float, t0_s: float = 0.0) -> None:
        """Fill the field cache for [t0_s, t0_s + duration_s] now (for real-time runs)."""
        if not is_finite_real(duration_s, 0.0):
            raise ValueError(f"duration_s: {duration_s!r} must be a non-negative number of seconds")
        self.field.precompute(t0_s, t0_s + duration_s)

    def _update_window(self, window: int) -> None:
        t_mid = (window + 0.5) * FRAME_WINDOW_S
        jd, fr = self.orbit.jd_utc(t_mid)
        tai_utc = tai_minus_utc_s(jd + fr)
        t_cy = self.orbit.tt_centuries(t_mid)
        self._m_teme = tuple(frames.teme_to_eci_matrix(t_cy).ravel().tolist())
        self._m_mod = tuple(frames.mod_to_eci_matrix(t_cy).ravel().tolist())
        self._tt_minus_utc_day = (tai_utc + TT_MINUS_TAI_S) / SECONDS_PER_DAY
        self._window = window

    def snapshot(self, t_s: float) -> WorldState:
        """The world state at t_s seconds after the start (see module docstring for frames and cost)."""
        if t_s == self._last_t:
            return self._last
        if not is_finite_real(t_s):
            raise ValueError(f"t_s: {t_s!r} is not a finite number of seconds")
        t_s = float(t_s)
        fr = self._fr0 + t_s / SECONDS_PER_DAY
        err, r_km, v_km_s = self._sat.sgp4(self._jd0, fr)
        if err:
            raise PropagationError(f"SGP4 error {err} at t_s={t_s}: {SGP4_ERRORS.get(err, '')}")
        window = math.floor(t_s / FRAME_WINDOW_S)
        if window != self._window:
            self._update_window(window)

        # TEME -> ECI
        tx, ty, tz = r_km[0] * KM_TO_M, r_km[1] * KM_TO_M, r_km[2] * KM_TO_M
        rx, ry, rz = _times(self._m_teme, tx, ty, tz)
        vx, vy, vz = _times(self._m_teme, v_km_s[0] * KM_TO_M, v_km_s[1] * KM_TO_M, v_km_s[2] * KM_TO_M)

        # TEME -> ECEF with GMST (IAU-1982), then WGS-84 geodetic (Bowring, two passes)
        t_ut1 = ((self._jd0 - JD_J2000) + fr + self._dut1_day) / DAYS_PER_JULIAN_CENTURY
        g0, g1, g2, g3 = frames.GMST_1982_S
        gmst = ((g0 + (g1 + (g2 + g3 * t_ut1) * t_ut1) * t_ut1) % SECONDS_PER_DAY) * (2.0 * math.pi / SECONDS_PER_DAY)
        cg, sg = math.cos(gmst), math.sin(gmst)
        ex, ey, ez = cg * tx + sg * ty, -sg * tx + cg * ty, tz
        p = math.hypot(ex, ey)
        a, b, e2, ep2 = frames.WGS84_A_M, frames.WGS84_B_M, frames.WGS84_E2, frames.WGS84_EP2
        beta = math.atan2(ez * a, p * b)
        for _ in range(2):
            sb, cb = math.sin(beta), math.cos(beta)
            lat = math.atan2(ez + ep2 * b * sb * sb * sb, p - e2 * a * cb * cb * cb)
            beta = math.atan2((1.0 - frames.WGS84_F) * math.sin(lat), math.cos(lat))
        sl = math.sin(lat)
        alt = p * math.cos(lat) + ez * sl - a * math.sqrt(1.0 - e2 * sl * sl)
        lon = math.atan2(ey, ex)

        # ORC: z = -r/|r|, y = -(r x v)/|r x v|, x = y x z
        hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
        r_norm = math.sqrt(rx * rx + ry * ry + rz * rz)
        h_norm = math.sqrt(hx * hx + hy * hy + hz * hz)
        zx, zy, zz = -rx / r_norm, -ry / r_norm, -rz / r_norm
        yx, yy, yz = -hx / h_norm, -hy / h_norm, -hz / h_norm
        xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx

        # Sun (mean of date -> ECI) and the conical shadow
        n_days = (self._jd0 - JD_J2000) + fr + self._tt_minus_utc_day
        qx, qy, qz = sun_position_mod_m_scalar(n_days)
        sx, sy, sz = _times(self._m_mod, qx, qy, qz)
        dx, dy, dz = sx - rx, sy - ry, sz - rz
        d_norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        fraction = sunlit_fraction_xyz(rx, ry, rz, sx, sy, sz)

        bx, by, bz = self.field.b_eci_nt_xyz(t_s)
        state = WorldState(
            t_s=t_s,
            r_eci_m=_readonly((rx, ry, rz)),
            v_eci_m_s=_readonly((vx, vy, vz)),
            r_ecef_m=_readonly((ex, ey, ez)),
            lat_deg=math.degrees(lat), lon_deg=math.degrees(lon), alt_m=alt,
            dcm_eci_to_orc=_readonly(((xx, xy, xz), (yx, yy, yz), (zx, zy, zz))),
            orbit_rate_rad_s=h_norm / (r_norm * r_norm),
            sun_eci=_readonly((dx / d_norm, dy / d_norm, dz / d_norm)),
            sun_distance_m=d_norm,
            sunlit_fraction=fraction,
            eclipse=fraction < self.eclipse_threshold,
            b_eci_nt=_readonly((bx, by, bz)),
            b_orc_nt=_readonly((xx * bx + xy * by + xz * bz, yx * bx + yy * by + yz * bz,
                                zx * bx + zy * by + zz * bz)),
            density_kg_m3=density_kg_m3(alt) if alt >= 0.0 else math.nan,
        )
        self._last_t, self._last = t_s, state
        return state
