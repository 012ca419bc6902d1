"""Onboard orbit: SGP4 from an uploaded TLE, expressed in ECI (J2000), ECEF and ORC.

The OBC's own model (it never imports the plant).  Frames are the plant's (plant/world/frames.py),
so star, Sun and field references agree with it to a fraction of an arcsecond:

* TEME: SGP4 output (``sgp4`` package, WGS-72, Vallado et al. 2006, AIAA 2006-6753).
* ECI: mean equator and equinox of J2000.0 (FK5, IAU-1976/1980), from TEME by
      r_ECI = P^T N^T R3(-Eq_eq) r_TEME                            (Vallado et al. 2006)
  with the frame rotations R1, R3 (R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]) and
    P = R3(-z) R2(theta) R3(-zeta)      IAU-1976 precession, J2000 -> mean of date (Lieske et al. 1977),
                                        zeta = 2306.2181" T + 0.30188" T^2 + 0.017998" T^3,
                                        theta = 2004.3109" T - 0.42665" T^2 - 0.041833" T^3,
                                        z = 2306.2181" T + 1.09468" T^2 + 0.018203" T^3;
    N = R1(-(eps + deps)) R3(-dpsi) R1(eps)   IAU-1980 nutation, here only its NUTATION_TERMS
                                        (the four largest terms), eps = 84381.448" - 46.8150" T;
    Eq_eq = dpsi cos(eps)               equation of the equinoxes (1982, no kinematic terms, as for TEME);
  T = Julian centuries of TT since J2000.0.
* ECEF (pseudo-Earth-fixed): r_ECEF = R3(GMST) r_TEME, IAU-1982 GMST (Aoki et al. 1982)
      GMST = 67310.54841 s + (876600 h + 8640184.812866 s) T_u + 0.093104 s T_u^2 - 6.2e-6 s T_u^3,
  T_u in Julian centuries of UT1 (UT1 = UTC + dut1_s); polar motion neglected (< 15 m on the ground).
* ORC: z = -r/|r| (nadir), y = -(r x v)/|r x v|, x = y x z; A_OI has these rows (v_orc = A_OI v_eci).
  Orbit rate w_o = |r x v| / |r|^2.

Accuracy of the truncated nutation.  TEME already has the true pole, and its x axis is the mean
equinox projected on the true equator, so an error in dpsi cancels in the equinox direction (the
R3(-Eq_eq) and R3(-dpsi) rotations nearly undo each other) and moves directions only through the pole,
by d(dpsi) sin(eps) and d(deps).  The 102 omitted IAU-1980 terms sum to 0.485" in dpsi and 0.113" in
deps (amplitude sums, the worst case), so the ECI realised here is within
    sqrt((0.485" sin 23.44 deg)^2 + 0.113"^2) ~ 0.23"  (bound: 0.193" + 0.113" = 0.31")
of the full IAU-76/FK5 J2000 frame.  Measured over 2000-2030 (a date every 1.8 days, TEME -> ECI matrices
compared as rotation angles): at most 0.13" from the full 106-term series (SOFA iauNut80 table) and
0.12" from the plant's 13-term one; on the Vallado et al. (2006) worked example 0.5 m at 10,200 km
(0.01"; tests/flightsw/adcs/test_onboard.py).  The star tracker's 0.02 deg is 72".

Onboard time: t_s = tick * TICK_S since ``epoch_utc`` (the OBC counts SYNC ticks of 5 ms).  TT = UTC +
(TAI - UTC) + 32.184 s; TAI - UTC is a parameter (default from the short leap-second table below).
The TEME -> ECI matrix is held for ``frame_hold_s`` (600 s: precession and nutation move it by
< 5e-6 "/s, i.e. < 0.002" over a window; it is evaluated at the window centre).
Cost per call on this machine (2 shared cores): ``state`` 11 us, ``eci`` 4.5 us, ``ecef_to_eci`` 4 us.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

import numpy as np
from sgp4.api import SGP4_ERRORS, WGS72, Satrec

from bus.checks import is_finite_real
from bus.contract import TICK_S

# --- constants -------------------------------------------------------------------------------
ARCSEC = math.pi / (180.0 * 3600.0)           # rad per arcsecond
TWO_PI = 2.0 * math.pi
SECONDS_PER_DAY = 86400.0
JD_J2000 = 2451545.0                          # 2000-01-01 12:00 TT
JD_UNIX_EPOCH = 2440587.5                     # 1970-01-01 00:00 UTC
DAYS_PER_CENTURY = 36525.0
TT_MINUS_TAI_S = 32.184
KM = 1000.0
DEFAULT_FRAME_HOLD_S = 600.0
DUT1_LIMIT_S = 0.9

# TAI - UTC from the given UTC date (IERS Bulletin C); earlier dates need ``tai_minus_utc_s`` given.
LEAP_SECONDS = (((1999, 1, 1), 32.0), ((2006, 1, 1), 33.0), ((2009, 1, 1), 34.0),
                ((2012, 7, 1), 35.0), ((2015, 7, 1), 36.0), ((2017, 1, 1), 37.0))

# IAU-1976 precession (arcsec; coefficients of T, T^2, T^3), Lieske et al. 1977
PRECESSION_ZETA = (2306.2181, 0.30188, 0.017998)
PRECESSION_THETA = (2004.3109, -0.42665, -0.041833)
PRECESSION_Z = (2306.2181, 1.09468, 0.018203)
OBLIQUITY_J2000_ARCSEC = 84381.448            # IAU-1980 mean obliquity at J2000
OBLIQUITY_RATE_ARCSEC_CY = -46.8150

# IAU-1980 Delaunay arguments F, D, Omega: arcsec at J2000 and arcsec per century (linear part;
# the T^2 terms, < 32" per century^2, change the nutation by < 1e-4")
ARG_F = (335778.877, 1342.0 * 1296000.0 + 295263.137)
ARG_D = (1072261.307, 1236.0 * 1296000.0 + 1105601.328)
ARG_OMEGA = (450160.280, -5.0 * 1296000.0 - 482890.539)
# The four largest IAU-1980 terms (Seidelmann 1982): multipliers of (F, D, Omega), then
# dpsi = (A + A' T) sin(arg), deps = (B + B' T) cos(arg), units 0.0001".
NUTATION_TERMS = (
    (0, 0, 1, -171996.0, -174.2, 92025.0, 8.9),      # 18.6 yr
    (2, -2, 2, -13187.0, -1.6, 5736.0, -3.1),       # semi-annual
    (2, 0, 2, -2274.0, -0.2, 977.0, -0.5),          # 13.7 d
    (0, 0, 2, 2062.0, 0.2, -895.0, 0.5),            # 9.3 yr
)
NUTATION_UNIT = 1e-4 * ARCSEC
NUTATION_OMITTED_DPSI_ARCSEC = 0.485          # amplitude sums of the omitted terms (see docstring)
NUTATION_OMITTED_DEPS_ARCSEC = 0.113
FRAME_ERROR_BOUND_ARCSEC = 0.31               # worst case vs the full series, see docstring

GMST_1982_S = (67310.54841, 876600.0 * 3600.0 + 8640184.812866, 0.093104, -6.2e-6)
EARTH_RATE_RAD_S = 7.292115146706979e-5       # Vallado 4th ed. eq. 3-76 (LOD = 0)
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


# --- elementary frame rotations ----------------------------------------------------------------
def rot1(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def rot2(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def rot3(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def _cubic(c: tuple[float, float, float], t: float) -> float:
    return ((c[2] * t + c[1]) * t + c[0]) * t


# --- precession, nutation, sidereal time -----------------------------------------------------
def precession_matrix(t_tt_cy: float) -> np.ndarray:
    """P with r_MOD = P r_J2000: R3(-z) R2(theta) R3(-zeta), IAU-1976."""
    zeta = _cubic(PRECESSION_ZETA, t_tt_cy) * ARCSEC
    theta = _cubic(PRECESSION_THETA, t_tt_cy) * ARCSEC
    z = _cubic(PRECESSION_Z, t_tt_cy) * ARCSEC
    return rot3(-z) @ rot2(theta) @ rot3(-zeta)


def mean_obliquity_rad(t_tt_cy: float) -> float:
    return (OBLIQUITY_J2000_ARCSEC + OBLIQUITY_RATE_ARCSEC_CY * t_tt_cy) * ARCSEC


def nutation_rad(t_tt_cy: float) -> tuple[float, float]:
    """(dpsi, deps) in rad from the NUTATION_TERMS of the IAU-1980 series."""
    f = (ARG_F[0] + ARG_F[1] * t_tt_cy) * ARCSEC
    d = (ARG_D[0] + ARG_D[1] * t_tt_cy) * ARCSEC
    om = (ARG_OMEGA[0] + ARG_OMEGA[1] * t_tt_cy) * ARCSEC
    dpsi = deps = 0.0
    for kf, kd, ko, a, a1, b, b1 in NUTATION_TERMS:
        arg = kf * f + kd * d + ko * om
        dpsi += (a + a1 * t_tt_cy) * math.sin(arg)
        deps += (b + b1 * t_tt_cy) * math.cos(arg)
    return dpsi * NUTATION_UNIT, deps * NUTATION_UNIT


def teme_to_eci_matrix(t_tt_cy: float) -> np.ndarray:
    """M with r_ECI(J2000) = M r_TEME = P^T N^T R3(-Eq_eq) r_TEME."""
    eps = mean_obliquity_rad(t_tt_cy)
    dpsi, deps = nutation_rad(t_tt_cy)
    n = rot1(-(eps + deps)) @ rot3(-dpsi) @ rot1(eps)
    return precession_matrix(t_tt_cy).T @ n.T @ rot3(-dpsi * math.cos(eps))


def gmst_rad(jd_ut1: float, fraction: float = 0.0) -> float:
    """IAU-1982 Greenwich mean sidereal time (rad, [0, 2 pi)) of a two-part UT1 Julian date."""
    t = ((jd_ut1 - JD_J2000) + fraction) / DAYS_PER_CENTURY
    c0, c1, c2, c3 = GMST_1982_S
    seconds = c0 + ((c3 * t + c2) * t + c1) * t
    return (seconds % SECONDS_PER_DAY) * (TWO_PI / SECONDS_PER_DAY)


# --- ORC, geodetic targets -----------------------------------------------------------------
def dcm_eci_to_orc(r_eci_m, v_eci_m_s) -> np.ndarray:
    """A_OI (rows x, y, z of ORC in ECI): z = -r/|r|, y = -(r x v)/|r x v|, x = y x z."""
    rx, ry, rz = (float(c) for c in r_eci_m)
    vx, vy, vz = (float(c) for c in v_eci_m_s)
    hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    kr = -1.0 / math.sqrt(rx * rx + ry * ry + rz * rz)
    kh = -1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
    zx, zy, zz = rx * kr, ry * kr, rz * kr
    yx, yy, yz = hx * kh, hy * kh, hz * kh
    return np.array([[yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx], [yx, yy, yz], [zx, zy, zz]])


def orbit_rate_rad_s(r_eci_m, v_eci_m_s) -> float:
    """w_o = |r x v| / |r|^2 (rad/s)."""
    rx, ry, rz = (float(c) for c in r_eci_m)
    vx, vy, vz = (float(c) for c in v_eci_m_s)
    hx, hy, hz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    return math.sqrt(hx * hx + hy * hy + hz * hz) / (rx * rx + ry * ry + rz * rz)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float = 0.0) -> np.ndarray:
    """WGS-84 geodetic point -> ECEF (m): N = a / sqrt(1 - e^2 sin^2 lat) (Vallado eq. 3-14)."""
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl = math.sin(la), math.cos(la)
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * sl * sl)
    return np.array([(n + alt_m) * cl * math.cos(lo), (n + alt_m) * cl * math.sin(lo),
                     (n * (1.0 - WGS84_E2) + alt_m) * sl])


# --- time and TLE helpers ------------------------------------------------------------------
def datetime_to_jd(dt: datetime) -> tuple[float, float]:
    """Two-part UTC Julian date (whole ending in .5, day fraction) of an aware or naive-UTC datetime."""
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    delta = dt - datetime(1970, 1, 1, tzinfo=timezone.utc)
    return JD_UNIX_EPOCH + delta.days, (delta.seconds + delta.microseconds * 1e-6) / SECONDS_PER_DAY


def _jd_to_datetime(jd: float, fr: float) -> datetime:
    days = (jd - JD_UNIX_EPOCH) + fr
    whole = math.floor(days)
    return datetime(1970, 1, 1, tzinfo=timezone.utc) + timedelta(
        days=whole, microseconds=round((days - whole) * SECONDS_PER_DAY * 1e6))


def leap_seconds(dt: datetime) -> float:
    """TAI - UTC (s) at a UTC date from LEAP_SECONDS; ValueError before its first entry."""
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    value = None
    for ymd, dat in LEAP_SECONDS:
        if dt >= datetime(*ymd, tzinfo=timezone.utc):
            value = dat
    if value is None:
        raise ValueError(f"tai_minus_utc_s: no table entry before {LEAP_SECONDS[0][0]}; give it explicitly")
    return value


def _tle_checksum_ok(line: str) -> bool:
    total = sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68])
    return line[68].isdigit() and total % 10 == int(line[68])


def parse_tle(line1: str, line2: str) -> Satrec:
    """sgp4 Satrec (WGS-72) of an uploaded TLE; ValueError naming the line for a bad one."""
    for n, line in ((1, line1), (2, line2)):
        if not isinstance(line, str) or len(line.rstrip()) != 69 or line[0] != str(n):
            raise ValueError(f"tle_line{n}: expected 69 columns starting with '{n}', got {line!r}")
        if not _tle_checksum_ok(line):
            raise ValueError(f"tle_line{n}: checksum (column 69) does not match")
    sat = Satrec.twoline2rv(line1, line2, WGS72)
    if sat.error:
        raise ValueError(f"tle_line2: sgp4 rejects the elements (error {sat.error})")
    return sat


def _real(name: str, value, lo: float, hi: float, lo_open: bool = False) -> float:
    if not is_finite_real(value, lo, hi, lo_open=lo_open):
        raise ValueError(f"{name}: {value!r} must be a finite number in {'(' if lo_open else '['}{lo}, {hi}]")
    return float(value)


@dataclass
class OrbitState:
    """Onboard orbit at one tick (ECI = J2000)."""
    tick: int
    t_s: float
    r_eci_m: np.ndarray
    v_eci_m_s: np.ndarray
    a_oi: np.ndarray            # ECI -> ORC DCM (rows = ORC axes in ECI)
    orbit_rate_rad_s: float
    gmst_rad: float


class OnboardOrbit:
    """SGP4 propagator on the OBC; times are ticks (or seconds) since ``epoch_utc``.

    ``epoch_utc``: datetime (naive = UTC) of tick 0; default the TLE epoch rounded to the millisecond
    (the plant's default scenario start).  ``dut1_s``: UT1 - UTC; ``tai_minus_utc_s``: default from
    LEAP_SECONDS at the epoch.  A new TLE is installed with ``upload_tle`` (the epoch is kept).
    """

    def __init__(self, tle_line1: str, tle_line2: str, epoch_utc: datetime | None = None,
                 dut1_s: float = 0.0, tai_minus_utc_s: float | None = None,
                 frame_hold_s: float = DEFAULT_FRAME_HOLD_S) -> None:
        self.sat = parse_tle(tle_line1, tle_line2)
        if epoch_utc is None:
            e = _jd_to_datetime(self.sat.jdsatepoch, self.sat.jdsatepochF)
            epoch_utc = e.replace(microsecond=0) + timedelta(milliseconds=round(e.microsecond / 1000))
        if not isinstance(epoch_utc, datetime):
            raise ValueError(f"epoch_utc: {epoch_utc!r} must be a datetime (UTC)")
        self.epoch_utc = epoch_utc if epoch_utc.tzinfo else epoch_utc.replace(tzinfo=timezone.utc)
        self.dut1_s = _real("dut1_s", dut1_s, -DUT1_LIMIT_S, DUT1_LIMIT_S)
        self.tai_minus_utc_s = (leap_seconds(self.epoch_utc) if tai_minus_utc_s is None
                                else _real("tai_minus_utc_s", tai_minus_utc_s, 0.0, 100.0))
        self.frame_hold_s = _real("frame_hold_s", frame_hold_s, 0.0, 86400.0, lo_open=True)
        self.jd0, self.fr0 = datetime_to_jd(self.epoch_utc)
        self._tt_day = (self.tai_minus_utc_s + TT_MINUS_TAI_S) / SECONDS_PER_DAY
        self._window: int | None = None
        self._m = np.eye(3)

    def upload_tle(self, tle_line1: str, tle_line2: str) -> None:
        """Replace the elements (ValueError leaves the old ones in place)."""
        self.sat = parse_tle(tle_line1, tle_line2)

    # --- time -----------------------------------------------------------------------------
    def t_s(self, tick: int) -> float:
        """Onboard seconds since the epoch: tick * TICK_S (bus/contract.py)."""
        return tick * TICK_S

    def tt_centuries(self, t_s: float) -> float:
        return ((self.jd0 - JD_J2000) + self.fr0 + t_s / SECONDS_PER_DAY + self._tt_day) / DAYS_PER_CENTURY

    def decimal_year(self, t_s: float) -> float:
        """UTC calendar year with fraction (IGRF's date argument)."""
        dt = self.epoch_utc + timedelta(seconds=t_s)
        start = datetime(dt.year, 1, 1, tzinfo=timezone.utc)
        length = (datetime(dt.year + 1, 1, 1, tzinfo=timezone.utc) - start).total_seconds()
        return dt.year + (dt - start).total_seconds() / length

    def gmst_rad(self, t_s: float) -> float:
        return gmst_rad(self.jd0, self.fr0 + (t_s + self.dut1_s) / SECONDS_PER_DAY)

    # --- frames ---------------------------------------------------------------------------
    def teme_to_eci(self, t_s: float) -> np.ndarray:
        """TEME -> ECI matrix, held per ``frame_hold_s`` window (evaluated at its centre)."""
        w = math.floor(t_s / self.frame_hold_s)
        if w != self._window:
            self._m = teme_to_eci_matrix(self.tt_centuries((w + 0.5) * self.frame_hold_s))
            self._window = w
        return self._m

    def ecef_to_eci(self, t_s: float) -> np.ndarray:
        """C with v_ECI = C v_ECEF (free vectors and positions): [TEME->ECI] R3(-GMST)."""
        return self.teme_to_eci(t_s) @ rot3(-self.gmst_rad(t_s))

    def eci_to_ecef(self, t_s: float) -> np.ndarray:
        return self.ecef_to_eci(t_s).T

    def target_eci(self, lat_deg: float, lon_deg: float, alt_m: float, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) in ECI of a ground target: r = C r_ECEF, v = w_E z x r."""
        r = self.ecef_to_eci(t_s) @ geodetic_to_ecef(lat_deg, lon_deg, alt_m)
        w = self.teme_to_eci(t_s)[:, 2] * EARTH_RATE_RAD_S      # Earth rotation axis (true pole) in ECI
        return r, np.cross(w, r)

    # --- states ---------------------------------------------------------------------------
    def teme(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """SGP4 position (m) and velocity (m/s) in TEME; RuntimeError on an SGP4 error (decay)."""
        err, r, v = self.sat.sgp4(self.jd0, self.fr0 + t_s / SECONDS_PER_DAY)
        if err:
            raise RuntimeError(f"onboard SGP4 error {err} at t_s={t_s}: {SGP4_ERRORS.get(err, '')}")
        return np.array(r) * KM, np.array(v) * KM

    def eci(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) in ECI (J2000); the matrix rate (< 1e-11 rad/s) is neglected."""
        r, v = self.teme(t_s)
        m = self.teme_to_eci(t_s)
        return m @ r, m @ v

    def ecef(self, t_s: float) -> np.ndarray:
        """Position (m) in ECEF (PEF): R3(GMST) r_TEME."""
        return rot3(self.gmst_rad(t_s)) @ self.teme(t_s)[0]

    def state(self, tick: int) -> OrbitState:
        """Everything the ADCS needs at a SYNC tick: r, v (ECI), A_OI, w_o, GMST."""
        t = self.t_s(tick)
        r, v = self.eci(t)
        return OrbitState(tick, t, r, v, dcm_eci_to_orc(r, v), orbit_rate_rad_s(r, v), self.gmst_rad(t))
