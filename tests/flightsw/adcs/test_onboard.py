"""Onboard orbit, field and Sun models (flightsw/adcs/onboard) against sgp4, Vallado 2006, pyIGRF and
the plant's world models (tests may import the plant; the flight software may not)."""
import math
from datetime import datetime, timezone

import numpy as np
import pytest
import pyIGRF
from sgp4.api import WGS72, Satrec, jday
from sgp4.propagation import gstime

from bus.contract import TICK_S
from flightsw.adcs.onboard import orbit as ob
from flightsw.adcs.onboard.field import OnboardField, igrf_ecef_nt, igrf_eci_nt
from flightsw.adcs.onboard.orbit import OnboardOrbit
from flightsw.adcs.onboard.sun import PENUMBRA, SUNLIT, UMBRA, OnboardSun
from plant.world import frames
from plant.world import sun as plant_sun
from plant.world.eclipse import sunlit_fraction_xyz
from plant.world.environment import World
from plant.world.field import field_eci_direct_nt
from plant.world.orbit import Orbit, dcm_eci_to_orc
from plant.world.tle import REFERENCE_TLE_LINE1 as L1, REFERENCE_TLE_LINE2 as L2

ARCSEC = math.pi / 648000.0
PERIOD_S = 5671.0                     # docs/reference.md: 15.2355 rev/day
# Vallado, Crawford, Hujsak and Kelso 2006 (AIAA 2006-6753) worked example, TAI-UTC = 32 s
VALLADO_UTC = datetime(2004, 4, 6, 7, 51, 28, 386009, tzinfo=timezone.utc)
VALLADO_DUT1_S = -0.4399619
VALLADO_R_TEME_KM = np.array([5094.18016210, 6127.64465950, 6380.34453270])
VALLADO_R_J2000_KM = np.array([5102.5096, 6123.01152, 6378.1363])
VALLADO_R_PEF_KM = np.array([-1033.4750313, 7901.3055856, 6380.3445328])
# Bounds asserted (measured values in the module docstrings)
FRAME_VS_PLANT_ARCSEC = 0.15          # measured 0.12" (2000-2030)
SUN_VS_PLANT_DEG = 0.01               # brief; measured 0.004 arcsec (same almanac)
FIELD_DIRECT_VS_PLANT_NT = 0.05       # measured 0.013 nT
FIELD_INTERP_NT = 0.5                 # measured 0.09 nT at 30 s
ECLIPSE_TIMING_S = 2.0                # measured 0.04 s (bisection to 0.05 s)


def angle_arcsec(a, b):
    c = float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.acos(max(-1.0, min(1.0, c))) / ARCSEC


def rotation_angle_arcsec(m1, m2):
    return math.acos(max(-1.0, min(1.0, (np.trace(m1 @ m2.T) - 1.0) / 2.0))) / ARCSEC


@pytest.fixture(scope="module")
def onboard():
    return OnboardOrbit(L1, L2)


@pytest.fixture(scope="module")
def plant_orbit():
    return Orbit()


# --- orbit ---------------------------------------------------------------------------------
def test_epoch_and_onboard_time_match_the_plant(onboard, plant_orbit):
    assert onboard.epoch_utc == plant_orbit.start_utc          # TLE epoch rounded to the millisecond
    assert onboard.t_s(200) == pytest.approx(1.0) and onboard.t_s(0) == 0.0
    assert onboard.tai_minus_utc_s == 35.0
    assert onboard.tt_centuries(100.0) == pytest.approx(plant_orbit.tt_centuries(100.0), abs=1e-13)
    assert onboard.decimal_year(0.0) == pytest.approx(2014.0 + (212 + 3 / 24 + 76 / 86400) / 365, abs=1e-9)


def test_teme_matches_sgp4_called_directly(onboard):
    sat = Satrec.twoline2rv(L1, L2, WGS72)
    start = onboard.epoch_utc
    for t_s in (0.0, 1234.5, PERIOD_S, 86400.0):
        jd, fr = jday(start.year, start.month, start.day, start.hour, start.minute,
                      start.second + start.microsecond * 1e-6 + t_s)
        err, r_km, v_km_s = sat.sgp4(jd, fr)
        r, v = onboard.teme(t_s)
        assert err == 0
        assert np.allclose(r, np.array(r_km) * 1e3, atol=1e-3)
        assert np.allclose(v, np.array(v_km_s) * 1e3, atol=1e-6)


def test_teme_to_j2000_on_the_vallado_2006_example():
    jd, fr = ob.datetime_to_jd(VALLADO_UTC)
    t = ((jd - ob.JD_J2000) + fr + (32.0 + ob.TT_MINUS_TAI_S) / 86400.0) / ob.DAYS_PER_CENTURY
    m = ob.teme_to_eci_matrix(t)
    r = m @ VALLADO_R_TEME_KM
    assert angle_arcsec(r, VALLADO_R_J2000_KM) < ob.FRAME_ERROR_BOUND_ARCSEC
    assert np.linalg.norm(r - VALLADO_R_J2000_KM) * 1e3 < 2.0          # measured 0.5 m
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-14)
    r_pef = ob.rot3(ob.gmst_rad(jd, fr + VALLADO_DUT1_S / 86400.0)) @ VALLADO_R_TEME_KM
    assert np.linalg.norm(r_pef - VALLADO_R_PEF_KM) * 1e3 < 0.05


def test_teme_to_j2000_agrees_with_the_plant_2000_to_2030():
    worst = max(rotation_angle_arcsec(ob.teme_to_eci_matrix(t), frames.teme_to_eci_matrix(t))
                for t in np.linspace(0.0, 0.30, 401))
    assert worst < FRAME_VS_PLANT_ARCSEC
    # and it is not trivially equal: TEME is about 0.2 deg from J2000 in 2014
    m = ob.teme_to_eci_matrix(0.146)
    assert 0.18 * 3600 < rotation_angle_arcsec(m, np.eye(3)) < 0.22 * 3600


def test_eci_state_orc_and_rate_agree_with_the_plant(onboard, plant_orbit):
    for t in np.linspace(0.0, 2 * PERIOD_S, 13):
        r, v = onboard.eci(float(t))
        rp, vp = plant_orbit.eci(float(t))
        assert np.linalg.norm(r - rp) < 5.0                          # 0.15" at 6900 km is 5 m
        assert np.linalg.norm(v - vp) < 5e-3
        st = onboard.state(round(t / TICK_S))
        assert rotation_angle_arcsec(st.a_oi, dcm_eci_to_orc(rp, vp)) < 1.0
        assert st.a_oi @ st.r_eci_m == pytest.approx([0, 0, -np.linalg.norm(st.r_eci_m)], abs=1e-6)
        assert st.orbit_rate_rad_s == pytest.approx(1.108e-3, rel=0.01)   # docs/reference.md
        assert np.allclose(st.a_oi @ st.a_oi.T, np.eye(3), atol=1e-12)


def test_gmst_and_ecef_agree_with_sgp4_and_the_plant(onboard, plant_orbit):
    for jd_ut1 in (2451545.0, 2456870.62587963, 2460000.25):
        assert ob.gmst_rad(jd_ut1) == pytest.approx(gstime(jd_ut1), abs=1e-9)
    for t in (0.0, 1000.0, 4000.0):
        assert np.linalg.norm(onboard.ecef(t) - plant_orbit.ecef(t)[0]) < 1e-3
        c = onboard.ecef_to_eci(t)
        assert np.allclose(c @ onboard.eci_to_ecef(t), np.eye(3), atol=1e-14)
        assert rotation_angle_arcsec(c, plant_orbit.ecef_to_eci_matrix(t)) < FRAME_VS_PLANT_ARCSEC
        assert np.linalg.norm(c @ onboard.ecef(t) - onboard.eci(t)[0]) < 1e-3


def test_ground_target_in_eci(onboard):
    lat, lon = -33.93, 18.87                                          # Stellenbosch
    r_ecef = ob.geodetic_to_ecef(lat, lon, 100.0)
    assert np.allclose(r_ecef, frames.geodetic_to_ecef(math.radians(lat), math.radians(lon), 100.0), atol=1e-6)
    r, v = onboard.target_eci(lat, lon, 100.0, 500.0)
    assert np.linalg.norm(r) == pytest.approx(np.linalg.norm(r_ecef), abs=1e-6)
    speed = ob.EARTH_RATE_RAD_S * math.hypot(r_ecef[0], r_ecef[1])
    assert np.linalg.norm(v) == pytest.approx(speed, rel=1e-6)
    r_next, _ = onboard.target_eci(lat, lon, 100.0, 501.0)
    r_prev, _ = onboard.target_eci(lat, lon, 100.0, 499.0)
    assert np.linalg.norm(0.5 * (r_next - r_prev) - v) < 1e-3        # v is the ECI rate of r


@pytest.mark.parametrize("kwargs, field", [
    ({"tle_line1": L1[:-1] + "0"}, "tle_line1"),
    ({"tle_line2": L2[:30]}, "tle_line2"),
    ({"dut1_s": 1.5}, "dut1_s"),
    ({"frame_hold_s": -1.0}, "frame_hold_s"),
    ({"epoch_utc": "2014-08-01"}, "epoch_utc"),
    ({"epoch_utc": datetime(1990, 1, 1)}, "tai_minus_utc_s"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    args = {"tle_line1": L1, "tle_line2": L2, **kwargs}
    with pytest.raises(ValueError, match=field):
        OnboardOrbit(**args)


# --- field ---------------------------------------------------------------------------------
def test_geocentric_igrf_matches_pyigrf_geodetic():
    for lat, lon, alt_m in ((0.0, 10.0, 500e3), (-33.9, 18.9, 0.0), (70.0, -120.0, 550e3)):
        r = frames.geodetic_to_ecef(math.radians(lat), math.radians(lon), alt_m)
        _, _, _, x, y, z, _ = pyIGRF.igrf_value(lat, lon % 360.0, alt_m / 1e3, 2014.6)
        ned = frames.ned_to_ecef_matrix(math.radians(lat), math.radians(lon))
        assert np.allclose(igrf_ecef_nt(r, 2014.6), ned @ np.array([x, y, z]), atol=0.05)


def test_field_direct_and_interpolated_agree_with_pyigrf_via_the_plant(onboard, plant_orbit):
    ts = np.sort(np.random.default_rng(7).uniform(0.0, PERIOD_S, 25))
    plant = field_eci_direct_nt(plant_orbit, ts)
    field = OnboardField(onboard)
    for t, bp in zip(ts, plant):
        assert np.abs(igrf_eci_nt(onboard, float(t)) - bp).max() < FIELD_DIRECT_VS_PLANT_NT
        assert np.abs(field.b_eci_nt(float(t)) - bp).max() < FIELD_INTERP_NT
    assert 20000 < np.linalg.norm(plant, axis=1).min() and np.linalg.norm(plant, axis=1).max() < 60000


def test_field_cache_keeps_four_nodes_and_evaluates_one_per_step(onboard):
    field = OnboardField(onboard, step_s=30.0)
    for t in range(0, 600):                        # 1 Hz for 10 minutes
        field.b_eci_nt_at_tick(t * 200)
    assert len(field._nodes) <= 4
    assert field.node_evaluations == 600 // 30 + 3
    with pytest.raises(ValueError, match="step_s"):
        OnboardField(onboard, step_s=0.0)


# --- Sun and eclipse --------------------------------------------------------------------
def test_sun_direction_agrees_with_the_plant(onboard, plant_orbit):
    sun = OnboardSun(onboard)
    for t in np.linspace(0.0, 365 * 86400.0, 24):
        s = sun.direction_eci(float(t))
        p = plant_sun.sun_direction_eci(plant_orbit.tt_centuries(float(t)))[0]
        assert angle_arcsec(s, p) < SUN_VS_PLANT_DEG * 3600
    world = World()
    for t in (0.0, 1500.0, 3000.0):                 # from the spacecraft (parallax included)
        ws = world.snapshot(t)
        assert angle_arcsec(sun.direction_eci(t, onboard.eci(t)[0]), ws.sun_eci) < SUN_VS_PLANT_DEG * 3600


def plant_eclipse_edges(plant_orbit, t0, t1):
    """Times where the plant's eclipse flag (sunlit fraction < 0.5) changes, to 0.05 s."""
    def eclipsed(t):
        r = plant_orbit.eci(t)[0]
        s = plant_sun.sun_position_eci_m(plant_orbit.tt_centuries(t))
        return sunlit_fraction_xyz(*r, *s) < 0.5
    edges, t, state = [], t0, eclipsed(t0)
    while t < t1:
        if eclipsed(t + 10.0) != state:
            a, b = t, t + 10.0
            while b - a > 0.05:
                m = 0.5 * (a + b)
                a, b = (m, b) if eclipsed(m) == state else (a, m)
            edges.append((0.5 * (a + b), not state))
            state = not state
        t += 10.0
    return edges


def test_eclipse_prediction_matches_the_plant(onboard, plant_orbit):
    sun = OnboardSun(onboard)
    edges = plant_eclipse_edges(plant_orbit, 0.0, 2 * PERIOD_S)
    entries = [t for t, into in edges if into]
    exits = [t for t, into in edges if not into]
    assert len(entries) == 2 and len(exits) == 2
    t = 0.0
    for k in range(2):
        entry, exit_ = sun.predict(t)
        assert abs(entry - entries[k]) < ECLIPSE_TIMING_S and abs(exit_ - exits[k]) < ECLIPSE_TIMING_S
        assert 1800 < exit_ - entry < 2400                           # about 35 min at beta ~ 30 deg
        mid = 0.5 * (entry + exit_)
        assert sun.eclipse(mid) and sun.shadow(mid) == UMBRA and not sun.eclipse(entry - 30.0)
        assert sun.shadow(entry - 30.0) == SUNLIT and sun.shadow(entry) == PENUMBRA
        t = exit_ + 1.0
    # in eclipse at the start: only the exit is given
    assert sun.predict(mid) == (None, pytest.approx(exit_, abs=0.1))
    # a margin shrinks the eclipse at both ends (about 1 s per 0.063 deg)
    e2, x2 = OnboardSun(onboard, margin_deg=0.5).predict(0.0)
    assert entries[0] + 3 < e2 and x2 < exits[0] - 3
    with pytest.raises(ValueError, match="margin_deg"):
        OnboardSun(onboard, margin_deg=float("nan"))
    with pytest.raises(ValueError, match="step_s"):
        sun.predict(0.0, step_s=0)
