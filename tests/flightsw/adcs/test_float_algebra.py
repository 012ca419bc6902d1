"""The flight-code style (plain float) attitude algebra, reference, control law and momentum
propagator against numpy formulations written here, over random inputs.

Where the float code does numpy's operations in numpy's order the results must be the same bits
(``==``); where the formulation is an independent one (the float row sum against OpenBLAS's fused
multiply-add product, integrated kinematics, composed DCMs), within the stated tolerance.
"""
import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control import reference as ref
from flightsw.adcs.control.attitude_control import (
    RPM_PER_RAD_S, AttitudeControlParams, QuaternionFeedback, control_torque, limit_torque, wheel_speed_command,
)
from flightsw.adcs.estimation.momentum_propagator import MomentumPropagator

comp = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(comp, comp, comp)
big = st.floats(-1e3, 1e3, allow_nan=False)
vec_big = st.tuples(big, big, big)


@st.composite
def quats(draw):
    q = np.array(draw(st.tuples(comp, comp, comp, comp)))
    n = float(np.linalg.norm(q))
    if n < 1e-3:
        q, n = np.array([0.1, -0.2, 0.3, 0.9]), float(np.linalg.norm([0.1, -0.2, 0.3, 0.9]))
    return tuple((q / n).tolist())


def np_skew(v):
    v = np.asarray(v, dtype=float)
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def np_multiply(p, q):
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    v = p[3] * q[:3] + q[3] * p[:3] - np.cross(p[:3], q[:3])
    return np.array([v[0], v[1], v[2], p[3] * q[3] - p[:3] @ q[:3]])


def np_normalise(q):
    q = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def np_dcm(q):
    q = np.asarray(q, dtype=float)
    e, w = q[:3], q[3]
    return (w * w - e @ e) * np.eye(3) + 2.0 * np.outer(e, e) - 2.0 * w * np_skew(e)


def np_conj(q):
    return np.array([-q[0], -q[1], -q[2], q[3]])


# ------------------------------------------------------------------ quaternion algebra

@given(vec_big, vec_big)
def test_vector_helpers_are_numpys_bits(a, b):
    an, bn = np.array(a), np.array(b)
    assert quat.cross_f(a, b) == tuple(np.cross(an, bn).tolist())
    assert quat.dot_f(a, b) == float(an @ bn)
    assert quat.norm_f(a) == float(np.linalg.norm(an))


@given(quats(), quats())
def test_multiply_is_numpys_bits_and_composes_dcms(p, q):
    pq = quat.multiply_f(p, q)
    assert pq == tuple(np_multiply(p, q).tolist())
    assert np.allclose(np_dcm(pq), np_dcm(p) @ np_dcm(q), atol=1e-14)          # A(p (x) q) = A(p) A(q)
    assert np.array_equal(quat.multiply(np.array(p), np.array(q)), np_multiply(p, q))


@given(quats())
def test_dcm_normalise_conjugate_are_numpys_bits(q):
    assert np.array_equal(np.reshape(quat.to_dcm_f(q), (3, 3)), np_dcm(q))
    assert np.array_equal(quat.to_dcm(np.array(q)), np_dcm(q))
    s = tuple(2.5 * x for x in q)
    assert quat.normalise_f(s) == tuple(np_normalise(s).tolist())
    assert quat.conjugate_f(q) == tuple(np_conj(q).tolist())
    a = np_dcm(q)
    assert np.allclose(a @ a.T, np.eye(3), atol=1e-14)


@given(quats(), vec_big)
def test_matrix_vector_products_against_the_dcm(q, v):
    a = np_dcm(q)
    a9 = quat.to_dcm_f(q)
    assert np.allclose(quat.mat_vec_f(a9, v), a @ np.array(v), rtol=0, atol=1e-12 * (1 + max(map(abs, v))))
    assert quat.mat_vec_blas(a9, v) == (a @ np.array(v)).tolist()            # numpy's product itself
    assert quat.mat_t_vec_f(a9, v) == tuple((a.T @ np.array(v)).tolist())    # numpy's order for A^T v
    d = (0.4, 0.0, 0.0, 0.0, 0.45, 0.0, 0.0, 0.0, 0.3)                     # a diagonal J: numpy's bits
    assert quat.mat_vec_f(d, v) == tuple((np.reshape(d, (3, 3)) @ np.array(v)).tolist())


@given(quats())
def test_from_dcm_inverts_to_dcm(q):
    q_back = quat.from_dcm_f(quat.to_dcm_f(q))
    assert q_back[3] >= 0.0
    assert np.allclose(q_back, q, atol=1e-12) or np.allclose(q_back, -np.array(q), atol=1e-12)   # q ~ -q
    assert np.array_equal(quat.from_dcm(np_dcm(q)), np.array(q_back))


@given(quats(), quats())
def test_error_and_angle_against_the_dcms(p, q):
    q_e = quat.error_f(p, q)
    assert q_e == tuple(np_normalise(np_multiply(q, np_conj(p))).tolist())
    # independent: the angle of A(q) A(p)^T from its trace
    c = (np.trace(np_dcm(q) @ np_dcm(p).T) - 1.0) / 2.0
    angle = quat.angle_rad_f(q_e)
    assert 0.0 <= angle <= math.pi
    assert math.cos(angle) == pytest.approx(c, abs=1e-12)
    assert quat.angle_rad(np.array(q_e)) == angle


@given(quats(), vec, st.floats(0.01, 2.0))
def test_propagate_against_integrated_kinematics(q, w, dt):
    """dq/dt = 1/2 [w; 0] (x) q integrated by numpy RK4 in 400 steps."""
    wv = np.array(w) * 0.5
    y = np.array(q)
    h = dt / 400

    def f(x):
        return 0.5 * np_multiply(np.array([*wv, 0.0]), x)
    for _ in range(400):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    got = quat.propagate_f(q, tuple(wv.tolist()), dt)
    y = y / np.linalg.norm(y)
    assert np.allclose(got, y, atol=1e-10) or np.allclose(got, -y, atol=1e-10)      # q ~ -q
    assert np.array_equal(quat.propagate(np.array(q), wv, dt), np.array(got))


def test_propagate_with_no_rate_returns_the_attitude():
    q = np.array([0.0, 0.0, 0.6, 0.8])
    assert quat.propagate(q, np.zeros(3), 1.0) is q
    assert quat.propagate_f((0.0, 0.0, 0.6, 0.8), (0.0, 0.0, 0.0), 1.0) == (0.0, 0.0, 0.6, 0.8)


# ------------------------------------------------------------------ reference (numpy formulation)

GM = ref.EarthModel().gm_m3_s2


def np_two_body(r, v, h):
    def acc(x):
        return -GM * x / float(np.linalg.norm(x)) ** 3
    k1r, k1v = v, acc(r)
    k2r, k2v = v + 0.5 * h * k1v, acc(r + 0.5 * h * k1r)
    k3r, k3v = v + 0.5 * h * k2v, acc(r + 0.5 * h * k2r)
    k4r, k4v = v + h * k3v, acc(r + h * k3r)
    return r + h / 6.0 * (k1r + 2 * k2r + 2 * k3r + k4r), v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)


def np_sun_frame(r, v, s):
    n = -r / np.linalg.norm(r)
    zp = n - (n @ s) * s
    z = zp / np.linalg.norm(zp)
    y = -s
    return np_from_dcm(np.vstack([np.cross(y, z), y, z]))


def np_from_dcm(a):
    tr = np.trace(a)
    i = int(np.argmax([tr, a[0, 0], a[1, 1], a[2, 2]]))
    if i == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = np.array([(a[1, 2] - a[2, 1]) / (4 * w), (a[2, 0] - a[0, 2]) / (4 * w), (a[0, 1] - a[1, 0]) / (4 * w), w])
    elif i == 1:
        x = 0.5 * np.sqrt(1.0 + 2 * a[0, 0] - tr)
        q = np.array([x, (a[0, 1] + a[1, 0]) / (4 * x), (a[0, 2] + a[2, 0]) / (4 * x), (a[1, 2] - a[2, 1]) / (4 * x)])
    elif i == 2:
        y = 0.5 * np.sqrt(1.0 + 2 * a[1, 1] - tr)
        q = np.array([(a[0, 1] + a[1, 0]) / (4 * y), y, (a[1, 2] + a[2, 1]) / (4 * y), (a[2, 0] - a[0, 2]) / (4 * y)])
    else:
        z = 0.5 * np.sqrt(1.0 + 2 * a[2, 2] - tr)
        q = np.array([(a[0, 2] + a[2, 0]) / (4 * z), (a[1, 2] + a[2, 1]) / (4 * z), z, (a[0, 1] - a[1, 0]) / (4 * z)])
    return np_normalise(q)


def np_rate(q0, q1, dt):
    dq = np_normalise(np_multiply(q1, np_conj(q0)))
    s = float(np.linalg.norm(dq[:3]))
    return dq[:3] / s * (2.0 * math.atan2(s, dq[3])) / dt


angle = st.floats(0.0, 2 * math.pi)


@given(angle, st.floats(0.2, math.pi - 0.2), angle, st.floats(6.6e6, 7.4e6), angle)
def test_sun_tracking_is_the_numpy_formulation_bit_for_bit(u, sun_polar, sun_lon, radius, raan):
    p = np.array([math.cos(raan), math.sin(raan), 0.0])
    qv = np.array([-math.sin(raan) * 0.1, math.cos(raan) * 0.1, 0.995])
    qv = qv - (qv @ p) * p
    qv = qv / np.linalg.norm(qv)
    vn = math.sqrt(GM / radius)
    r = radius * (math.cos(u) * p + math.sin(u) * qv)
    v = vn * (-math.sin(u) * p + math.cos(u) * qv)
    s = np.array([math.sin(sun_polar) * math.cos(sun_lon), math.sin(sun_polar) * math.sin(sun_lon), math.cos(sun_polar)])
    s = s / np.linalg.norm(s)
    n = -r / np.linalg.norm(r)
    if np.linalg.norm(n - (n @ s) * s) < 1e-3:
        return                                      # near the degenerate geometry, tested elsewhere
    got = ref.sun_tracking(r, v, s, 10.0)
    assert np.array_equal(got.q_ti, np_sun_frame(r, v, s))
    rm, vm = np_two_body(r, v, -1.0)
    rp, vp = np_two_body(r, v, 1.0)
    assert np.array_equal(ref.propagate_two_body(r, v, 1.0)[0], rp)
    assert np.array_equal(got.w_ti_t, np_rate(np_sun_frame(rm, vm, s), np_sun_frame(rp, vp, s), 2.0))
    # independent of the finite difference: the rate turns the frame as propagated over 0.01 s
    q_next = quat.propagate_f(got.q_ti, got.w_ti_t, 0.01)
    r1, v1 = np_two_body(r, v, 0.01)
    turned = float(np.linalg.norm(got.w_ti_t)) * 0.01
    assert quat.angle_rad_f(quat.error_f(np_sun_frame(r1, v1, s), q_next)) < 1e-3 * turned + 1e-12


@given(angle, st.floats(6.6e6, 7.4e6))
def test_nadir_axes_against_numpy(u, radius):
    r = radius * np.array([math.cos(u), math.sin(u), 0.1])
    v = math.sqrt(GM / radius) * np.array([-math.sin(u), math.cos(u), 0.05])
    z = -r / np.linalg.norm(r)
    y = -np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    assert np.array_equal(ref.orc_axes(r, v), np.vstack([np.cross(y, z), y, z]))
    assert ref.orbit_rate(r, v) == float(np.linalg.norm(np.cross(r, v)) / (r @ r))
    assert np.allclose(ref.nadir(r, v).dcm(), np.vstack([np.cross(y, z), y, z]), atol=1e-12)


# ------------------------------------------------------------------ control law and propagator

def np_attitude_error(q_bi, q_ti):
    """q_bi (x) q_ti^-1 of the inputs normalised (as check_quaternion does)."""
    q_bi, q_ti = np.asarray(q_bi) / np.linalg.norm(q_bi), np.asarray(q_ti) / np.linalg.norm(q_ti)
    return np_normalise(np_multiply(q_bi, np_conj(q_ti)))


def np_control_torque(q_bi, w, q_ti, wt, hw, p, dwt):
    q_e = np_attitude_error(q_bi, q_ti)
    a = np_dcm(q_e)
    w_t = a @ wt
    w_e = w - w_t
    w_c = -(p.kp / p.kd) * q_e[:3]
    if np.linalg.norm(w_c) > p.max_slew_rate_rad_s:
        w_c *= p.max_slew_rate_rad_s / np.linalg.norm(w_c)
    j = np.asarray(p.inertia_sbc_kgm2)
    return -p.kd * (j @ (w_e - w_c)) + np.cross(w, j @ w + hw) + j @ (a @ dwt - np.cross(w_e, w_t))


@given(quats(), quats(), vec, vec, vec, vec)
def test_control_torque_against_numpy(q_bi, q_ti, w, wt, hw, dwt):
    p = AttitudeControlParams()
    scale = 0.05
    w, wt, dwt = (np.array(x) * scale for x in (w, wt, dwt))
    hw = np.array(hw) * 0.02
    n, limited, ang = control_torque(q_bi, w, q_ti, wt, hw, p, dwt)
    want = np_control_torque(np.array(q_bi), w, np.array(q_ti), wt, hw, p, dwt)
    assert np.array_equal(n, want)                    # numpy's bits (diagonal J, DCM products numpy's)
    assert ang == quat.angle_rad(np_attitude_error(q_bi, q_ti))
    omega = hw / p.wheel_inertia_kgm2                  # wheel speeds whose momentum is hw
    cmd = QuaternionFeedback(p).update(q_bi, w, q_ti, wt, wheel_speed_rad_s=omega, dw_ti_t=dwt)
    tau = -np.linalg.solve(np.asarray(p.wheel_axes_sbc).T, want)
    peak = np.max(np.abs(tau))
    tau = tau * (p.max_wheel_torque_nm / peak if peak > p.max_wheel_torque_nm else 1.0)
    assert np.allclose(cmd.wheel_torque_nm, tau, rtol=1e-9, atol=1e-15)
    assert cmd.torque_saturated == (peak > p.max_wheel_torque_nm)
    ref_rpm = np.clip((omega + cmd.wheel_torque_nm * p.period_s / p.wheel_inertia_kgm2) * RPM_PER_RAD_S,
                      -p.max_wheel_speed_rpm, p.max_wheel_speed_rpm)
    assert np.array_equal(cmd.wheel_speed_ref_rpm, ref_rpm)
    assert np.array_equal(wheel_speed_command(omega, cmd.wheel_torque_nm, p)[0], ref_rpm)


def test_limit_torque_with_skewed_wheel_axes_solves_the_axes():
    c = 1 / math.sqrt(2)
    p = AttitudeControlParams(wheel_axes_sbc=((1.0, 0.0, 0.0), (c, c, 0.0), (0.0, 0.0, 1.0)))
    n = np.array([1e-3, -2e-3, 0.5e-3])
    n_lim, tau, scale = limit_torque(n, p)
    assert scale == 1.0
    assert np.allclose(np.asarray(p.wheel_axes_sbc).T @ tau, -n, rtol=1e-14, atol=1e-18)


@given(quats(), vec, vec, vec, st.floats(0.01, 0.3))
def test_momentum_propagator_against_numpy(q, w, hw, torque, span):
    j = np.diag([0.40, 0.45, 0.30])
    w, hw, torque = np.array(w) * 0.02, np.array(hw) * 0.01, np.array(torque) * 1e-6
    hw_rate = np.array([1e-4, -2e-4, 5e-5])

    def h_w_at(t):
        return hw + hw_rate * t
    prop = MomentumPropagator(j)
    prop.seed(0.0, np.array(q), w, h_w_at(0.0), torque)
    got_q, got_w = prop.advance(span, h_w_at)
    # numpy formulation of the same midpoint scheme
    a = np_dcm(q)
    h_i, n_i = a.T @ (j @ w + hw), a.T @ torque
    assert np.array_equal(prop.torque_i, n_i)
    n = max(1, math.ceil(span / 0.05 - 1e-9))
    qn, t = np.array(q), 0.0

    def rate(qq, tt):           # the momentum held at t, brought to tt by the inertially fixed torque
        return np.linalg.inv(j) @ (np_dcm(qq) @ (h_i + n_i * (tt - t)) - h_w_at(tt))
    for _ in range(n):
        h = span / n
        q_mid = quat.propagate(qn, rate(qn, t), 0.5 * h)
        qn = quat.propagate(qn, rate(q_mid, t + 0.5 * h), h)
        h_i = h_i + n_i * h
        t += h
    assert np.array_equal(got_q, qn)
    assert np.array_equal(got_w, rate(qn, t))
