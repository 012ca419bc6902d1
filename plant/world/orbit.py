"""Orbit of the spacecraft: SGP4 from a TLE, expressed in ECI, ECEF, WGS-84 geodetic and ORC.

Propagation uses the ``sgp4`` package (Vallado et al. 2006, AIAA 2006-6753, the reference SGP4 with
WGS-72 constants), whose output is in TEME.  ``t_s`` is elapsed seconds since the scenario start (a UTC
instant, default the TLE epoch).  Frames (see ``plant.world.frames``):

* ECI: mean equator and equinox of J2000.0 (FK5/IAU-1976-1980), within 0.1 arcsec of the GCRF;
* ECEF: pseudo-Earth-fixed (GMST-1982 rotation of TEME, polar motion neglected);
* ORC (orbit reference coordinates, docs/reference.md):
      z_orc = -r/|r| (nadir),  y_orc = -(r x v)/|r x v| (negative orbit normal),  x_orc = y_orc x z_orc
  (close to the velocity direction).  ``dcm_eci_to_orc`` has these unit vectors as its rows, so
  v_orc = A v_eci.
* orbit rate: w_o = |r x v| / |r|^2, the instantaneous angular rate of the radius vector (rad/s).
"""
from __future__ import annotations

import math
from datetime import datetime, timedelta

import numpy as np
from sgp4.api import SGP4_ERRORS

from plant.world import frames
from plant.world.timescale import (DUT1_LIMIT_S, SECONDS_PER_DAY, datetime_to_jd, jd_to_datetime,
                                   parse_utc, tai_minus_utc_s, tt_centuries)
from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2, Tle, parse_tle

KM_TO_M = 1000.0
SECONDS_PER_MINUTE = 60.0           # sgp4 keeps its rates in rad/min


class PropagationError(RuntimeError):
    """SGP4 reported an error (e.g. decay) at the requested time."""


class Orbit:
    """SGP4 orbit from a TLE with the time axis t_s in seconds since ``start_utc``.

    Parameters: ``tle`` (a parsed ``Tle``; default the reference TLE), ``start_utc`` (datetime or ISO
    string, default the TLE epoch), ``dut1_s`` (UT1 - UTC in seconds, |dut1_s| < 0.9, default 0:
    the Earth-rotation angle is then up to 13.5 arcsec off, i.e. < 0.5 km in ECEF position).
    """

    def __init__(self, tle: Tle | None = None, start_utc: datetime | str | None = None, dut1_s: float = 0.0):
        if tle is None:
            tle = parse_tle(REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2)
        if not isinstance(tle, Tle):
            raise ValueError(f"tle: expected a parsed Tle, got {type(tle).__name__}")
        if not (isinstance(dut1_s, (int, float, np.integer, np.floating)) and abs(dut1_s) < DUT1_LIMIT_S):
            raise ValueError(f"dut1_s: {dut1_s!r} is not a number of seconds with |UT1-UTC| < {DUT1_LIMIT_S}")
        self.tle = tle
        self.satrec = tle.satrec()
        if start_utc is None:   # the TLE epoch, rounded to the millisecond (its resolution is 0.864 ms)
            epoch = jd_to_datetime(self.satrec.jdsatepoch, self.satrec.jdsatepochF)
            start_utc = epoch.replace(microsecond=0) + timedelta(milliseconds=round(epoch.microsecond / 1000))
        self.start_utc = parse_utc(start_utc, "start_utc")
        self.jd0, self.fr0 = datetime_to_jd(self.start_utc)
        tai_minus_utc_s(self.jd0 + self.fr0)          # validates the date against the leap-second table
        self.dut1_s = float(dut1_s)
        # Kozai mean motion from the TLE, rad/s, and the nodal period from SGP4's secular rates
        self.mean_motion_rad_s = self.satrec.no_kozai / SECONDS_PER_MINUTE
        self.period_s = 2.0 * math.pi / self.mean_motion_rad_s
        self.nodal_period_s = 2.0 * math.pi / ((self.satrec.mdot + self.satrec.argpdot) / SECONDS_PER_MINUTE)

    # --- time ------------------------------------------------------------------------------
    def jd_utc(self, t_s: float | np.ndarray) -> tuple:
        """Two-part UTC Julian date (whole, fraction) of t_s; the fraction has the shape of t_s."""
        if np.ndim(t_s) == 0:
            return self.jd0, self.fr0 + float(t_s) / SECONDS_PER_DAY
        return self.jd0, self.fr0 + np.asarray(t_s, dtype=float) / SECONDS_PER_DAY

    def tt_centuries(self, t_s: float | np.ndarray) -> float | np.ndarray:
        """Julian centuries of TT from J2000.0 at t_s."""
        jd, fr = self.jd_utc(t_s)
        return tt_centuries(jd + fr)

    def gmst_rad(self, t_s: float | np.ndarray) -> float | np.ndarray:
        """IAU-1982 GMST at t_s, with UT1 = UTC + dut1_s."""
        jd, fr = self.jd_utc(t_s)
        return frames.gmst_rad(jd, fr + self.dut1_s / SECONDS_PER_DAY)

    # --- states --------------------------------------------------------------------------
    def teme(self, t_s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SGP4 position (m) and velocity (m/s) in TEME; t_s scalar -> (3,), array (N,) -> (N,3)."""
        jd, fr = self.jd_utc(t_s)
        if np.ndim(t_s) == 0:
            err, r_km, v_km_s = self.satrec.sgp4(jd, fr)
            if err:
                raise PropagationError(f"SGP4 error {err} at t_s={float(t_s)}: {SGP4_ERRORS.get(err, '')}")
            return np.array(r_km) * KM_TO_M, np.array(v_km_s) * KM_TO_M
        fr = np.ravel(fr)
        err, r_km, v_km_s = self.satrec.sgp4_array(np.full_like(fr, jd), fr)
        if np.any(err):
            i = int(np.flatnonzero(err)[0])
            raise PropagationError(f"SGP4 error {err[i]} at t_s={np.ravel(t_s)[i]}: {SGP4_ERRORS.get(int(err[i]), '')}")
        shape = np.shape(t_s) + (3,)
        return r_km.reshape(shape) * KM_TO_M, v_km_s.reshape(shape) * KM_TO_M

    def eci(self, t_s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) in ECI (J2000 mean equator and equinox).

        The TEME -> ECI matrix is applied to the velocity as well; its own rate (precession and
        nutation, < 1e-11 rad/s) contributes < 1e-4 m/s and is neglected.
        """
        r_teme, v_teme = self.teme(t_s)
        m = frames.teme_to_eci_matrix(self.tt_centuries(t_s))
        return frames.apply(m, r_teme), frames.apply(m, v_teme)

    def ecef(self, t_s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and Earth-relative velocity (m/s) in ECEF (PEF, polar motion neglected)."""
        r_teme, v_teme = self.teme(t_s)
        return frames.teme_to_ecef(r_teme, v_teme, self.gmst_rad(t_s))

    def geodetic(self, t_s: float | np.ndarray) -> tuple:
        """WGS-84 geodetic latitude (deg), east longitude in (-180, 180] (deg), height (m)."""
        r_ecef, _ = self.ecef(t_s)
        lat, lon, alt = frames.ecef_to_geodetic(r_ecef)
        return np.degrees(lat), np.degrees(lon), alt

    def ecef_to_eci_matrix(self, t_s: float | np.ndarray) -> np.ndarray:
        """M with v_ECI = M v_ECEF for free vectors (e.g. the magnetic field): [TEME->ECI] R3(-GMST)."""
        return frames.teme_to_eci_matrix(self.tt_centuries(t_s)) @ frames.rot3(-self.gmst_rad(t_s))


def dcm_eci_to_orc(r_eci_m: np.ndarray, v_eci_m_s: np.ndarray) -> np.ndarray:
    """DCM A (rows x_orc, y_orc, z_orc in ECI) with v_orc = A v_eci; (...,3) inputs -> (...,3,3).

    z = -r/|r|, y = -(r x v)/|r x v|, x = y x z (docs/reference.md, Frames).
    """
    r = np.asarray(r_eci_m, dtype=float)
    h = np.cross(r, np.asarray(v_eci_m_s, dtype=float))
    z = -r / np.linalg.norm(r, axis=-1, keepdims=True)
    y = -h / np.linalg.norm(h, axis=-1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-2)


def orbit_rate_rad_s(r_eci_m: np.ndarray, v_eci_m_s: np.ndarray) -> float | np.ndarray:
    """Instantaneous orbit rate |r x v| / |r|^2 (rad/s)."""
    r = np.asarray(r_eci_m, dtype=float)
    h = np.cross(r, np.asarray(v_eci_m_s, dtype=float))
    return np.linalg.norm(h, axis=-1) / np.sum(r * r, axis=-1)
