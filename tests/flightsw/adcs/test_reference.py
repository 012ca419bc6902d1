"""Reference attitudes: frame properties, nadir, sun tracking, FMC imaging (pitch rate and ground-track
speed), target tracking (boresight on the target), and the rates against propagated attitudes."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control.reference import (
    EarthModel, ReferenceParams, fmc_geometry, fmc_imaging, geodetic_to_ecef, nadir, orbit_rate,
    propagate_two_body, rate_from_attitudes, sun_tracking, target_tracking,
)

E = EarthModel()
A = E.mean_radius_m + 500e3
V = math.sqrt(E.gm_m3_s2 / A)
INC = math.radians(97.4)
W_EARTH = 7.292115e-5


def state(u):
    """Circular 500 km orbit (above the mean radius) at argument of latitude u, RAAN 30 deg."""
    raan = math.radians(30.0)
    p = np.array([math.cos(raan), math.sin(raan), 0.0])
    q = np.array([-math.sin(raan) * math.cos(INC), math.cos(raan) * math.cos(INC), math.sin(INC)])
    return A * (math.cos(u) * p + math.sin(u) * q), V * (-math.sin(u) * p + math.cos(u) * q)


def ecef_to_eci(t):
    g = 1.2 + W_EARTH * t
    c, s = math.cos(g), math.sin(g)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def check_frame(ref):
    a = ref.dcm()
    assert np.allclose(a @ a.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(a) == pytest.approx(1.0, abs=1e-12)
    assert abs(np.linalg.norm(ref.q_ti) - 1.0) < 1e-12
    return a


def rate_consistent(make, r, v, t, ref, dt=0.5, tol=1e-7):
    """The returned rate carries the attitude from t - dt to t + dt (central difference)."""
    rm, vm = propagate_two_body(r, v, -dt)
    rp, vp = propagate_two_body(r, v, dt)
    w = rate_from_attitudes(make(rm, vm, t - dt).q_ti, make(rp, vp, t + dt).q_ti, 2 * dt)
    assert np.allclose(ref.w_ti_t, w, atol=tol)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 2 * math.pi))
def test_nadir_is_the_orc(u):
    r, v = state(u)
    ref = nadir(r, v)
    a = check_frame(ref)
    assert np.allclose(a[2], -r / np.linalg.norm(r), atol=1e-12)             # Z down
    n = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    assert np.allclose(a[1], -n, atol=1e-12)                                 # Y = -orbit normal
    assert a[0] @ v > 0.99 * np.linalg.norm(v)                               # X along the velocity
    assert ref.w_ti_t == pytest.approx([0.0, -V / A, 0.0])
    assert orbit_rate(r, v) == pytest.approx(1.108e-3, rel=2e-3)   # docs/reference.md: 1.108e-3 rad/s
    rate_consistent(lambda rr, vv, tt: nadir(rr, vv), r, v, 0.0, ref, tol=1e-10)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_sun_tracking_puts_minus_y_on_the_sun(u, s):
    s = np.array(s)
    if np.linalg.norm(s) < 0.1:
        return
    s /= np.linalg.norm(s)
    r, v = state(u)
    ref = sun_tracking(r, v, s)
    a = check_frame(ref)
    assert np.allclose(-a[1], s, atol=1e-12)
    nad = -r / np.linalg.norm(r)
    if not ref.degenerate:
        # +Z as near nadir as a frame with -Y on the sun allows: the angle is 90 deg - angle(s, nadir)
        assert a[2] @ nad == pytest.approx(math.sqrt(max(0.0, 1 - (s @ nad) ** 2)), abs=1e-9)
        # near the nadir line the frame turns fast about the Sun line and two central differences
        # (1 s in the reference, 0.5 s here) differ by their O(dt^2) terms: compare away from it
        if abs(s @ nad) < math.cos(math.radians(20.0)):
            rate_consistent(lambda rr, vv, tt: sun_tracking(rr, vv, s), r, v, 0.0, ref, tol=1e-6)


def test_sun_along_nadir_is_flagged():
    r, v = state(0.3)
    ref = sun_tracking(r, v, -r / np.linalg.norm(r))
    assert ref.degenerate
    check_frame(ref)


def test_fmc_pitch_rate_at_500_km_k4():
    r, v = state(1.0)
    vg, h = fmc_geometry(r, v)
    assert h == pytest.approx(500e3)
    ref = fmc_imaging(r, v, 100.0, 100.0)
    # (1 - 1/K) Vg / h = 0.75 * 7059 / 500e3 rad/s: docs/reference.md's "about 0.61 deg/s"
    assert math.degrees(-ref.pitch_rate_rad_s) == pytest.approx(0.61, abs=0.005)
    assert -ref.pitch_rate_rad_s == pytest.approx(0.75 * vg / h)
    assert np.allclose(ref.q_ti, nadir(r, v).q_ti, atol=1e-12)               # at t_c: nadir
    # the rate about Y is the orbit rate plus the pitch-back, both about -Y
    assert ref.w_ti_t == pytest.approx([0.0, ref.pitch_rate_rad_s - orbit_rate(r, v), 0.0])
    # pitch from +a to -a over the window
    early = fmc_imaging(r, v, 70.0, 100.0)
    late = fmc_imaging(r, v, 130.0, 100.0)
    assert early.pitch_rad > 0 and late.pitch_rad == pytest.approx(-early.pitch_rad)
    assert math.degrees(early.pitch_rad) == pytest.approx(math.degrees(math.atan(0.75 * vg * 30 / h)))
    outside = fmc_imaging(r, v, 131.0, 100.0)
    assert not outside.in_window and outside.pitch_rate_rad_s == 0.0
    assert outside.pitch_rad == pytest.approx(late.pitch_rad)


def ground_point(ref, r):
    """Where the +Z boresight meets the spherical earth (mean radius)."""
    d = ref.dcm()[2]
    b = r @ d
    c = r @ r - E.mean_radius_m ** 2
    return r + (-b - math.sqrt(b * b - c)) * d


@pytest.mark.parametrize("roll_deg", [0.0, 20.0, -30.0])
def test_fmc_ground_track_moves_at_vg_over_k(roll_deg):
    """Independent check on a spherical earth: the boresight's ground point, found by ray-sphere
    intersection, moves at Vg / K: within 0.3 % at t_c (the strip's cos(psi) <= 0.11 % included),
    1.7 % slow at +-20 s where the tangent-plane pitch law meets the curvature (measured)."""
    t_c = 0.0
    r0, v0 = state(0.4)
    vg, _ = fmc_geometry(r0, v0)
    roll = math.radians(roll_deg)
    for t in (-20.0, 0.0, 20.0):
        dt = 0.5
        pts = []
        for tt in (t - dt, t + dt):
            r, v = propagate_two_body(r0, v0, tt) if tt else (r0, v0)
            pts.append(ground_point(fmc_imaging(r, v, tt, t_c, roll), r))
        # the earth does not turn in this check (the model neglects its rotation too)
        speed = np.linalg.norm(pts[1] - pts[0]) / (2 * dt)
        assert speed == pytest.approx(vg / 4, rel=0.025 if t else 0.003), (t, speed, vg / 4)
    ref = fmc_imaging(r0, v0, t_c, t_c, roll)
    # at t_c the boresight is the nadir rolled by the offset, +Z towards -Y_orc for positive roll
    z_o = nadir(r0, v0).dcm() @ ref.dcm()[2]
    assert z_o == pytest.approx([0.0, -math.sin(roll), math.cos(roll)], abs=1e-12)


def test_fmc_rates_are_consistent():
    r, v = state(2.0)
    for t in (-25.0, 0.0, 12.0):
        rr, vv = propagate_two_body(r, v, t) if t else (r, v)
        ref = fmc_imaging(rr, vv, t, 0.0, math.radians(25.0))
        check_frame(ref)
        rate_consistent(lambda a, b, tt: fmc_imaging(a, b, tt, 0.0, math.radians(25.0)), rr, vv, t, ref, dt=0.05,
                        tol=1e-7)


def test_roll_offset_limit():
    r, v = state(0.0)
    fmc_imaging(r, v, 0.0, 0.0, math.radians(30.0))
    with pytest.raises(ValueError, match="roll_offset_rad"):
        fmc_imaging(r, v, 0.0, 0.0, math.radians(30.5))
    with pytest.raises(ValueError, match="roll_offset_rad"):
        fmc_imaging(r, v, 0.0, 0.0, math.nan)
    with pytest.raises(ValueError, match="fmc_factor"):
        ReferenceParams(fmc_factor=0.5)
    with pytest.raises(ValueError, match="max_roll_offset_rad"):
        ReferenceParams(max_roll_offset_rad=math.radians(95.0))


def test_geodetic_to_ecef_wgs84():
    assert geodetic_to_ecef(0.0, 0.0, 0.0) == pytest.approx([6378137.0, 0.0, 0.0])
    assert geodetic_to_ecef(math.pi / 2, 0.0, 0.0) == pytest.approx([0.0, 0.0, 6356752.314245], abs=1e-3)
    p = geodetic_to_ecef(math.radians(-33.93), math.radians(18.86), 100.0)   # Stellenbosch-ish
    assert np.linalg.norm(p) == pytest.approx(6372000, abs=2000)
    with pytest.raises(ValueError, match="lat_rad"):
        geodetic_to_ecef(2.0, 0.0, 0.0)


def test_target_tracking_boresight_hits_the_target():
    u, t = 0.8, 300.0
    r, v = state(u)
    # a target 2 deg of latitude off the sub-satellite point
    sub = ecef_to_eci(t).T @ r
    lat = math.asin(sub[2] / np.linalg.norm(sub)) + math.radians(2.0)
    lon = math.atan2(sub[1], sub[0]) + math.radians(1.0)
    ref = target_tracking(r, v, t, lat, lon, 150.0, ecef_to_eci)
    a = check_frame(ref)
    r_t = ecef_to_eci(t) @ geodetic_to_ecef(lat, lon, 150.0)
    los = (r_t - r) / np.linalg.norm(r_t - r)
    assert np.allclose(a[2], los, atol=1e-12)                               # +Z on the target
    assert ref.visible and ref.range_m == pytest.approx(np.linalg.norm(r_t - r))
    y_o = -np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    assert a[1] @ y_o == pytest.approx(math.sqrt(1 - (y_o @ los) ** 2), abs=1e-9)   # Y nearest -normal
    rate_consistent(lambda rr, vv, tt: target_tracking(rr, vv, tt, lat, lon, 150.0, ecef_to_eci),
                    r, v, t, ref, tol=1e-6)
    # the rate is the sight line's: a few tenths of a deg/s near the target at 500 km
    assert 0.2 < math.degrees(np.linalg.norm(ref.w_ti_t)) < 2.0
    # a target on the far side of the earth is flagged
    far = target_tracking(r, v, t, -lat, lon + math.pi, 0.0, ecef_to_eci)
    assert not far.visible


def test_target_tracking_rejects_a_bad_rotation_function():
    r, v = state(0.0)
    with pytest.raises(ValueError, match="ecef_to_eci"):
        target_tracking(r, v, 0.0, 0.0, 0.0, 0.0, lambda t: np.full((3, 3), np.nan))


def test_rate_from_attitudes_inverts_propagation():
    q = quat.from_axis_angle(np.array([1.0, 2.0, -1.0]), 0.7)
    w = np.array([0.01, -0.02, 0.005])
    assert rate_from_attitudes(q, quat.propagate(q, w, 2.0), 2.0) == pytest.approx(w, abs=1e-15)


def test_bad_state_raises():
    with pytest.raises(ValueError, match="r_eci_m"):
        nadir([0, 0, 0], [7000, 0, 0])
    with pytest.raises(ValueError, match="v_eci_m_s"):
        nadir([7e6, 0, 0], [1.0, 0, 0])
    with pytest.raises(ValueError, match="sun_eci"):
        sun_tracking([7e6, 0, 0], [0, 7500, 0], [math.nan, 0, 0])
