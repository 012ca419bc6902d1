"""SGP4 orbit, frames and ORC (plant/world/orbit.py, frames.py, timescale.py)."""
import math
from datetime import datetime, timezone

import numpy as np
import pytest
from sgp4.api import WGS72, Satrec, jday
from sgp4.propagation import gstime

from plant.world import frames
from plant.world.orbit import Orbit, dcm_eci_to_orc, orbit_rate_rad_s
from plant.world.timescale import datetime_to_jd, tai_minus_utc_s, tt_centuries
from plant.world.tle import REFERENCE_TLE_LINE1 as L1, REFERENCE_TLE_LINE2 as L2

# Vallado, Crawford, Hujsak and Kelso, "Revisiting Spacetrack Report #3", AIAA 2006-6753, worked
# example of the TEME conversions: 2004-04-06 07:51:28.386009 UTC, UT1-UTC = -0.4399619 s, TAI-UTC = 32 s.
VALLADO_UTC = datetime(2004, 4, 6, 7, 51, 28, 386009, tzinfo=timezone.utc)
VALLADO_DUT1_S = -0.4399619
VALLADO_R_TEME_KM = np.array([5094.18016210, 6127.64465950, 6380.34453270])
VALLADO_V_TEME_KM_S = np.array([-4.746131487, 0.785818041, 5.531931288])
VALLADO_R_J2000_KM = np.array([5102.5096, 6123.01152, 6378.1363])            # IAU-76/FK5 J2000, no EOP corrections
VALLADO_V_J2000_KM_S = np.array([-4.74322016, 0.79053650, 5.53375528])
VALLADO_R_PEF_KM = np.array([-1033.4750313, 7901.3055856, 6380.3445328])
VALLADO_V_PEF_KM_S = np.array([-3.2256327, -2.8724425, 5.5319312])
MEAN_MOTION_REV_DAY = 15.2355       # docs/reference.md


@pytest.fixture(scope="module")
def orbit():
    return Orbit()


def test_teme_matches_sgp4_called_directly(orbit):
    sat = Satrec.twoline2rv(L1, L2, WGS72)
    for t_s in (0.0, 1234.5, 5671.0, 86400.0):
        start = datetime(2014, 8, 1, 3, 1, 16, tzinfo=timezone.utc)
        jd, fr = jday(start.year, start.month, start.day, start.hour, start.minute, start.second + t_s)
        err, r_km, v_km_s = sat.sgp4(jd, fr)
        r_m, v_m_s = orbit.teme(t_s)
        assert err == 0
        assert np.allclose(r_m, np.array(r_km) * 1e3, atol=1e-3)
        assert np.allclose(v_m_s, np.array(v_km_s) * 1e3, atol=1e-6)
    r_arr, _ = orbit.teme(np.array([0.0, 1234.5]))
    assert np.allclose(r_arr[1], orbit.teme(1234.5)[0], atol=1e-6)


def test_teme_to_eci_against_vallado_2006_example():
    jd, fr = datetime_to_jd(VALLADO_UTC)
    assert tai_minus_utc_s(jd + fr) == 32.0
    m = frames.teme_to_eci_matrix(tt_centuries(jd + fr))
    # 1 m at 10,000 km is 0.02 arcsec; the truncated nutation series is bounded by 0.1 arcsec
    assert np.linalg.norm(m @ VALLADO_R_TEME_KM - VALLADO_R_J2000_KM) * 1e3 < 1.0
    assert np.linalg.norm(m @ VALLADO_V_TEME_KM_S - VALLADO_V_J2000_KM_S) * 1e3 < 1e-2
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-14) and np.linalg.det(m) == pytest.approx(1.0)


def test_teme_to_ecef_against_vallado_2006_example():
    jd, fr = datetime_to_jd(VALLADO_UTC)
    gmst = frames.gmst_rad(jd, fr + VALLADO_DUT1_S / 86400.0)
    r, v = frames.teme_to_ecef(VALLADO_R_TEME_KM * 1e3, VALLADO_V_TEME_KM_S * 1e3, gmst)
    assert np.linalg.norm(r - VALLADO_R_PEF_KM * 1e3) < 0.05
    assert np.linalg.norm(v - VALLADO_V_PEF_KM_S * 1e3) < 1e-3


def test_gmst_matches_sgp4_gstime():
    for jd_ut1 in (2451545.0, 2456870.62587963, 2460000.25):
        assert frames.gmst_rad(jd_ut1) == pytest.approx(gstime(jd_ut1), abs=1e-9)


def test_eci_is_about_0p2_deg_from_teme_in_2014(orbit):
    # docs/reference.md: TEME is about 0.2 deg from J2000 in 2014 (14.6 years of 50.3"/yr precession)
    m = frames.teme_to_eci_matrix(orbit.tt_centuries(0.0))
    angle_deg = math.degrees(math.acos((np.trace(m) - 1.0) / 2.0))
    assert 0.18 < angle_deg < 0.22


def test_orbit_period_matches_mean_motion(orbit):
    """Ascending-node crossings (ECI z from - to +) over three orbits, located by bisection.

    SGP4's J2 secular rates make the nodal period 3.6 s longer than 86400/15.2355 = 5670.97 s
    (2 pi / (Mdot + omegadot)); allow 0.1 % for that against the mean motion, and 1 s against
    SGP4's own secular rates.
    """
    def z(t):
        return orbit.eci(t)[0][2]

    t = np.arange(0.0, 3 * 5800.0, 30.0)
    zs = orbit.eci(t)[0][:, 2]
    crossings = []
    for i in np.flatnonzero((zs[:-1] < 0) & (zs[1:] >= 0)):
        lo, hi = t[i], t[i + 1]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if z(mid) < 0 else (lo, mid)
        crossings.append(0.5 * (lo + hi))
    periods = np.diff(crossings)
    assert len(periods) >= 2
    assert np.all(np.abs(periods - 86400.0 / MEAN_MOTION_REV_DAY) < 1e-3 * 86400.0 / MEAN_MOTION_REV_DAY)
    assert np.all(np.abs(periods - orbit.nodal_period_s) < 1.0)
    assert orbit.period_s == pytest.approx(86400.0 / MEAN_MOTION_REV_DAY, rel=1e-9)


def test_orc_is_orthonormal_right_handed_with_z_nadir(orbit):
    r, v = orbit.eci(np.linspace(0.0, 5671.0, 50))
    a = dcm_eci_to_orc(r, v)
    assert np.allclose(a @ np.swapaxes(a, -1, -2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(a), 1.0, atol=1e-12)
    r_hat = r / np.linalg.norm(r, axis=1, keepdims=True)
    assert np.allclose(a[:, 2, :], -r_hat, atol=1e-12)                     # z to nadir
    assert np.allclose(np.einsum("nij,nj->ni", a, -r_hat), [0, 0, 1], atol=1e-12)
    h = np.cross(r, v)
    assert np.allclose(a[:, 1, :], -h / np.linalg.norm(h, axis=1, keepdims=True), atol=1e-12)
    v_hat = v / np.linalg.norm(v, axis=1, keepdims=True)
    assert np.all(np.einsum("ni,ni->n", a[:, 0, :], v_hat) > 0.9999)        # x about along velocity


def test_orbit_rate_is_close_to_mean_motion(orbit):
    r, v = orbit.eci(np.linspace(0.0, 5671.0, 20))
    w = orbit_rate_rad_s(r, v)
    assert np.allclose(w, 2 * math.pi * MEAN_MOTION_REV_DAY / 86400.0, rtol=5e-3)   # 1.108e-3 rad/s


def test_geodetic_round_trip_and_axes():
    lat = np.radians([-89.9, -45.0, 0.0, 30.0, 81.9, 90.0])
    lon = np.radians([-170.0, -10.0, 0.0, 45.0, 100.0, 0.0])
    alt = np.array([0.0, 500e3, 497e3, 524e3, 10e3, 500e3])
    la, lo, h = frames.ecef_to_geodetic(frames.geodetic_to_ecef(lat, lon, alt))
    assert np.allclose(la, lat, atol=1e-11) and np.allclose(h, alt, atol=1e-3)
    assert np.allclose(np.cos(lo - lon)[:-1], 1.0)
    # on the axes the answer is known without the formulas: a + h on the equator, b + h at the pole
    la, lo, h = frames.ecef_to_geodetic(np.array([[frames.WGS84_A_M + 5e5, 0, 0], [0, 0, frames.WGS84_B_M + 5e5]]))
    assert np.allclose(h, 5e5, atol=1e-6) and np.allclose(np.degrees(la), [0.0, 90.0])


def test_reference_orbit_altitude_is_about_500_km(orbit):
    _, _, alt = orbit.geodetic(np.linspace(0.0, 5671.0, 100))
    assert 480e3 < alt.min() and alt.max() < 530e3


def test_ecef_matches_independent_gmst_rotation(orbit):
    t = 3000.0
    r_teme, _ = orbit.teme(t)
    jd, fr = orbit.jd_utc(t)
    g = gstime(jd + fr)
    expected = np.array([math.cos(g) * r_teme[0] + math.sin(g) * r_teme[1],
                         -math.sin(g) * r_teme[0] + math.cos(g) * r_teme[1], r_teme[2]])
    assert np.allclose(orbit.ecef(t)[0], expected, atol=1e-2)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="start_utc"):
        Orbit(start_utc="yesterday")
    with pytest.raises(ValueError, match="dut1_s"):
        Orbit(dut1_s=1.5)
    with pytest.raises(ValueError, match="1972"):
        Orbit(start_utc="1965-01-01T00:00:00Z")
