"""B-dot and Y-Thomson: the laws' algebra, the field-rate filter, parameter checks, and closed loops on
the plant's gyrostat in a tilted-dipole field along a circular 500 km orbit with on-time quantisation."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flightsw.adcs.control.bdot import (
    DEFAULT_GAIN_NMS, BdotController, BdotParams, FieldRateFilter, YThomsonController, YThomsonParams,
    avanzini_gain, bdot_dipole, field_spin_rate_y, y_thomson_dipole,
)
from flightsw.mtq.on_time import OnTimeParams, dipole_to_on_times
from plant.dynamics import Gyrostat
from plant.quaternion import quat_to_dcm

vec = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3).map(np.array)

# ----------------------------------------------------------------------------- test world
# Circular 500 km orbit at the seed's inclination, and a dipole field tilted 11 deg from the spin axis,
# turning with the earth: B = B0 (Re/r)^3 (3 (m.r^) r^ - m), m pointing to the south (as the earth's).
MU, RE = 3.986004418e14, 6371.0e3
A_ORBIT = RE + 500e3
N_ORBIT = math.sqrt(MU / A_ORBIT ** 3)
PERIOD = 2 * math.pi / N_ORBIT
INC = math.radians(97.4)
B0, TILT, W_EARTH = 3.12e-5, math.radians(11.0), 7.292115e-5


def field_eci(t):
    u = N_ORBIT * t
    rh = (math.cos(u), math.cos(INC) * math.sin(u), math.sin(INC) * math.sin(u))
    g = W_EARTH * t
    m = (-math.sin(TILT) * math.cos(g), -math.sin(TILT) * math.sin(g), -math.cos(TILT))
    md = m[0] * rh[0] + m[1] * rh[1] + m[2] * rh[2]
    k = B0 * (RE / A_ORBIT) ** 3
    return tuple(k * (3 * md * rh[i] - m[i]) for i in range(3))


def to_body(q, b):
    a = quat_to_dcm(q)
    return tuple(a[i][0] * b[0] + a[i][1] * b[1] + a[i][2] * b[2] for i in range(3))


def run_magnetic(ctrl, w0_rad_s, seconds, noise_t=0.5e-6, seed=7):
    """1 s periods: sample the field (plus 0.5 uT noise) at the period boundary, command on-times,
    apply the period-averaged dipole over the next second (RK4 step of 1 s, the torque m x B
    evaluated at each stage with the field turned into the current body attitude).  Sampling at the
    boundary instead of 0.9 s into the previous period shifts the sample by 0.1 s (0.2 deg at 2 deg/s)."""
    rng = np.random.default_rng(seed)
    g = Gyrostat(q_bi=(0.1, -0.2, 0.3, 0.9), w_bi_sbc=w0_rad_s)
    p = OnTimeParams()
    t_hist, w_hist, est = [], [], []
    for k in range(seconds):
        b = np.array(to_body(g.q_bi, field_eci(float(k)))) + rng.normal(0.0, noise_t, 3)
        out = ctrl.update(b)
        m = dipole_to_on_times(out.dipole_sbc_am2, p).effective_dipole_am2

        def torque(tt, q, w, m=m):
            bb = to_body(q, field_eci(tt))
            return (m[1] * bb[2] - m[2] * bb[1], m[2] * bb[0] - m[0] * bb[2], m[0] * bb[1] - m[1] * bb[0])
        g.step(dt_s=1.0, torque_ext_fn=torque)
        t_hist.append(g.t_s)
        w_hist.append(list(g.w_bi_sbc))
        est.append(out.spin_rate_y_rad_s)
    return np.array(t_hist), np.degrees(np.array(w_hist)), est


# ----------------------------------------------------------------------------- the laws

def test_avanzini_gain_for_the_reference_orbit():
    # k = 2 w_o (1 + sin xi_m) J_min = 2 * 1.108e-3 * (1 + sin 97.4 deg) * 0.30
    assert DEFAULT_GAIN_NMS == pytest.approx(2 * 1.108e-3 * (1 + math.sin(math.radians(97.4))) * 0.30)
    assert DEFAULT_GAIN_NMS == pytest.approx(1.324e-3, rel=1e-3)
    assert avanzini_gain(1e-3, 0.0, 1.0) == pytest.approx(2e-3)


@settings(max_examples=200, deadline=None)
@given(vec, vec, st.floats(0.2, 3.0))
def test_bdot_torque_damps_the_rate_normal_to_the_field(w, b_dir, scale):
    if np.linalg.norm(b_dir) < 1e-3:
        return
    b = b_dir / np.linalg.norm(b_dir) * 30e-6 * scale
    w = 0.05 * w
    b_dot = -np.cross(w, b)                      # field fixed in inertial space, seen from the body
    k = DEFAULT_GAIN_NMS
    m = bdot_dipole(b, b_dot, k)
    assert abs(m @ b) <= 1e-9 * np.linalg.norm(m) * np.linalg.norm(b) + 1e-30   # no wasted parallel part
    bh = b / np.linalg.norm(b)
    assert np.allclose(np.cross(m, b), -k * (w - (w @ bh) * bh), atol=1e-15)   # m x B = -k w_perp
    assert np.cross(m, b) @ w <= 1e-18                                          # dissipative


def test_bdot_units_scale_as_one_over_field():
    w = np.radians([2.0, -1.0, 0.5])
    b = np.array([20e-6, -10e-6, 30e-6])
    m1 = bdot_dipole(b, -np.cross(w, b), DEFAULT_GAIN_NMS)
    m2 = bdot_dipole(2 * b, -np.cross(w, 2 * b), DEFAULT_GAIN_NMS)
    assert np.allclose(m2, m1 / 2)
    # order of magnitude: k w / |B| = 1.3e-3 * 0.035 / 39e-6, about 1 A m^2 at 2 deg/s
    assert 0.3 < np.linalg.norm(m1) < 2.0
    assert np.all(bdot_dipole(np.zeros(3), np.ones(3), 1.0) == 0.0)


def test_rate_filter():
    f = FieldRateFilter(1.0, 0.0)
    assert f.update([0, 0, 0]) is None
    assert np.allclose(f.update([1.0, 2.0, -3.0]), [1.0, 2.0, -3.0])           # raw difference
    f = FieldRateFilter(1.0, 5.0)
    a = math.exp(-1.0 / 5.0)
    assert f.a == pytest.approx(a)
    f.update([0, 0, 0])
    assert np.allclose(f.update([1, 1, 1]), [1, 1, 1])                         # starts at the first difference
    y = f.update([1, 1, 1])                                                     # rate drops to 0
    assert np.allclose(y, a)
    assert np.allclose(f.update([1, 1, 1]), a * a)
    for k in range(200):                                                        # a ramp is followed exactly
        y = f.update([1 + 0.5 * (k + 1), 0, 0])
    assert y[0] == pytest.approx(0.5, rel=1e-6)
    f.reset()
    assert f.update([0, 0, 0]) is None


def test_controller_sample_handling():
    c = BdotController()
    out = c.update([20e-6, 0, 30e-6])
    assert not out.valid and np.all(out.dipole_sbc_am2 == 0)
    assert c.update([20e-6, 1e-6, 30e-6]).valid
    assert not c.update(None).valid                                              # a gap resets the filter
    assert not c.update([20e-6, 1e-6, 30e-6]).valid
    assert not c.update([math.nan, 0, 0]).valid
    assert not c.update([1e-7, 0, 0]).valid                                      # below min_field_t


@pytest.mark.parametrize("field, value", [("gain_nms", math.nan), ("gain_nms", -1.0),
                                          ("filter_time_constant_s", -1.0), ("period_s", 0.0),
                                          ("min_field_t", math.inf)])
def test_bad_bdot_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BdotParams(**{field: value})


@pytest.mark.parametrize("field", ["spin_rate_ref_rad_s", "field_rate_y_rad_s", "spin_gain_nms"])
def test_bad_y_thomson_parameters_name_the_field(field):
    with pytest.raises(ValueError, match=field):
        YThomsonParams(**{field: math.nan})


@settings(max_examples=100, deadline=None)
@given(vec, st.floats(-0.1, 0.1))
def test_field_turn_rate_measures_a_pure_y_spin(b_dir, w_y):
    b = 40e-6 * b_dir
    if b[0] ** 2 + b[2] ** 2 < 1e-14:
        return
    b_dot = -np.cross([0.0, w_y, 0.0], b)
    assert field_spin_rate_y(b, b_dot) == pytest.approx(w_y, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(vec, vec, st.floats(-0.05, 0.05))
def test_y_thomson_torques(b_dir, w, w_y_ref):
    b = 40e-6 * b_dir
    if np.linalg.norm(b) < 1e-6:
        return
    w = 0.05 * w
    p = YThomsonParams(spin_rate_ref_rad_s=w_y_ref, field_rate_y_rad_s=0.0)
    b_dot = -np.cross(w, b)
    m, w_est = y_thomson_dipole(b, b_dot, p)
    # the Y dipole is the B-dot's Y component: its torque m_y (B_z, 0, -B_x) dissipates x-z rate
    t_damp = np.cross([0.0, m[1], 0.0], b)
    assert t_damp[1] == 0.0 and t_damp @ w <= 1e-18
    # the x-z dipole turns the body about Y against the rate error
    e = w_est - w_y_ref
    t_spin = np.cross([m[0], 0.0, m[2]], b)
    expect = -p.spin_gain_nms * e * (abs(b[0]) + abs(b[2])) / np.linalg.norm(b)
    assert t_spin[1] == pytest.approx(expect, abs=1e-15)
    assert t_spin[1] * e <= 0.0


# ----------------------------------------------------------------------------- closed loops

def test_bdot_detumbles_from_2_deg_s_per_axis():
    """(i) 2 deg/s on each axis (3.5 deg/s) to below 0.5 deg/s, with 0.5 uT magnetometer noise and
    the 10 ms on-time grid; measured: below 0.5 deg/s for good after about 1030 s (0.18 orbit)."""
    w0 = [math.radians(2.0)] * 3
    t, w, _ = run_magnetic(BdotController(), w0, int(PERIOD))
    rate = np.linalg.norm(w, axis=1)
    assert rate[0] > 3.4
    above = np.nonzero(rate >= 0.5)[0]
    t_detumbled = t[above[-1]] if len(above) else 0.0
    print(f"B-dot: |w| < 0.5 deg/s from t = {t_detumbled:.0f} s on; final {rate[-1]:.3f} deg/s")
    assert t_detumbled < 0.5 * PERIOD                       # well within the "few orbits"
    assert rate[-1000:].max() < 0.3                         # residual: the field's ~2 w_o turn rate


def test_y_thomson_spins_up_about_y_and_damps_x_z():
    w0 = [math.radians(2.0)] * 3
    ref = math.radians(-1.0)
    t, w, est = run_magnetic(YThomsonController(YThomsonParams(spin_rate_ref_rad_s=ref)), w0, int(PERIOD))
    late = w[-1500:]
    print(f"Y-Thomson: last 1500 s, w_y {late[:, 1].mean():.3f} deg/s, max |w_x|, |w_z| "
          f"{np.abs(late[:, 0]).max():.4f}, {np.abs(late[:, 2]).max():.4f} deg/s")
    assert np.abs(late[:, 1] - math.degrees(ref)).max() < 0.1
    assert np.abs(late[:, [0, 2]]).max() < 0.05
