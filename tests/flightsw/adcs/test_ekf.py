"""Gyro-less MEKF against simulated truth.

Truth: plant.dynamics.Gyrostat (RK4, 0.1 s steps) with three spinning wheels, a random unmodelled
torque (white at the filter's rate random walk density, held per filter step, so the filter's
process model is right and consistency can be tested), optional commanded wheel torques.
Orbit and references (test-local, simple but physical): circular 500 km orbit, i = 97.4 deg,
a tilted dipole field of 30 uT at the equator (24-48 uT at 500 km), a fixed inertial Sun direction.
Sensors (docs/reference.md): magnetometer 0.5 uT per axis; coarse sun sensor 3 deg (max error 9 deg);
star tracker 3 star vectors per frame within 20 deg of the boresight [0, 1/sqrt2, -1/sqrt2],
0.02 deg per axis.  Errors are computed with the plant's own quaternion code.

Stated bounds (measured values in brackets, with the seeds used here):
- mag + CSS, tumbling 2 deg/s per axis, from 20 deg / 0.5 deg/s per axis: < 3 deg from 30 s on
  [2.25 deg; seeds 1-6: 1.1-2.3 during the rate transient], < 2 deg from 100 s [0.62; seeds 1-6
  0.43-0.95], < 1 deg after 200 s [0.43; 0.43-0.72; RMS 0.24 deg against a filter 1-sigma of about
  0.19 deg per axis], rate RMS < 0.03 deg/s [0.009] and max < 0.1 deg/s [0.014; 0.012-0.043].
- star tracker (3 vectors), from 20 deg, tumbling and inertial: < 0.2 deg from 5 s [0.039, 0.045],
  RMS < 0.05 deg = 180 arcsec after 60 s [0.019, 0.020 deg = 68, 72 arcsec], max < 0.1 deg [0.053,
  0.056], rate RMS < 0.01 deg/s [0.003].  (The truth's random torque, 3-4e-6 N m, dominates; with
  a 10x quieter truth and filter the RMS is about 36 arcsec and 1.7 arcsec/s.)
- 10 Hz, mag + CSS: < 1 deg after 100 s [0.45 deg, RMS 0.21], rate < 0.05 deg/s [0.009].
- NEES: mean over 8 runs of the time-averaged 6-dof NEES within the two-sided 99 % chi-square
  bounds for 8 runs, [chi2_48(0.005)/8, chi2_48(0.995)/8] = [3.3, 9.6] (Bar-Shalom, Li &
  Kirubarajan 2001, Sec. 5.4; a time average is no more dispersed than one sample) [6.44; runs
  2.4-10.8]; mean NIS per vector within 2 +- 0.3 [2.02].
- gating: every 30 deg CSS outlier rejected [28 of 28, no false rejection], error < 1 deg [0.42].
- eclipse, magnetometer only for 1600 s after a sunlit start: < 3 deg [1.14 deg, RMS 0.34],
  rate < 0.1 deg/s [0.025].
- wheels at 300-400 rad/s and 1 mNm commanded wheel torques: rate error < 0.02 deg/s [0.006],
  RMS attitude < 0.05 deg [0.020]; the same filter fed no wheel momentum or torque loses track
  [3.9 deg/s, 127 deg RMS].
- health: trips (reason ``nis``) within 40 s when the magnetometer turns 30 deg inconsistent [12 s].
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flightsw.adcs.estimation import (
    CHI2_2DOF_999,
    Ekf,
    EkfParams,
    VectorMeasurement,
    apply_error,
    error_dynamics_matrix,
    tangent_innovation,
    transition_matrix,
    vector_measurement_jacobian,
)
from flightsw.adcs.estimation.ekf_params import OPTIONAL_STATES
from plant.dynamics import INERTIA_SBC_KGM2, Gyrostat
from plant.quaternion import quat_conjugate, quat_from_axis_angle, quat_multiply, quat_to_dcm

DEG = math.pi / 180.0
J = np.array(INERTIA_SBC_KGM2)
R_EARTH_M = 6371e3
R_ORBIT_M = R_EARTH_M + 500e3
ORBIT_RATE = 2.0 * math.pi / 5671.0                  # docs/reference.md: 5671 s period
INCLINATION = 97.4 * DEG
RAAN = 275.0 * DEG
DIPOLE = np.array([0.05, -0.1, -1.0]) / np.linalg.norm([0.05, -0.1, -1.0])
B_EQUATOR_UT = 30.0
SUN_I = np.array([0.3, -0.9, 0.3]) / np.linalg.norm([0.3, -0.9, 0.3])
ST_BORESIGHT = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
ST_FOV_RAD = 20.0 * DEG
MAG_NOISE_UT = 0.5
CSS_SIGMA = 3.0 * DEG
ST_SIGMA = 0.02 * DEG


# ----------------------------------------------------------------------------- truth and sensors

def field_i_ut(t: float) -> np.ndarray:
    u = 0.3 + ORBIT_RATE * t
    p = np.array([math.cos(u), math.sin(u) * math.cos(INCLINATION), math.sin(u) * math.sin(INCLINATION)])
    c, s = math.cos(RAAN), math.sin(RAAN)
    rh = np.array([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
    return B_EQUATOR_UT * (R_EARTH_M / R_ORBIT_M) ** 3 * (3.0 * (DIPOLE @ rh) * rh - DIPOLE)


def tangential_noise(b: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    n = rng.standard_normal(3) * sigma
    v = b + n - (n @ b) * b
    return v / np.linalg.norm(v)


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by ``angle`` about ``axis`` (the transpose of a frame rotation)."""
    return np.array(quat_to_dcm(quat_from_axis_angle(axis, angle))).T @ v


def error_vector(q_true, q_est) -> np.ndarray:
    """Body-frame rotation vector dtheta with q_true = dq(dtheta) (x) q_est (plant code)."""
    dq = quat_multiply(tuple(q_true), quat_conjugate(tuple(float(x) for x in q_est)))
    v = np.array(dq[:3])
    s = float(np.linalg.norm(v))
    if s == 0.0:
        return np.zeros(3)
    return v / s * 2.0 * math.atan2(s, abs(dq[3])) * (1.0 if dq[3] >= 0 else -1.0)


def measurements(a_true: np.ndarray, t: float, rng, sensors, sunlit=True, mag_attitude_error=None):
    out = []
    if "mag" in sensors:
        bi = field_i_ut(t)
        a_mag = a_true if mag_attitude_error is None else mag_attitude_error @ a_true
        bb = a_mag @ bi + rng.standard_normal(3) * MAG_NOISE_UT
        out.append(VectorMeasurement(bb, bi, MAG_NOISE_UT / np.linalg.norm(bb), "mag"))
    if "css" in sensors and sunlit:
        b_sun = tangential_noise(a_true @ SUN_I, CSS_SIGMA, rng)
        out.append(VectorMeasurement(b_sun, SUN_I, CSS_SIGMA, "css"))
    if "star" in sensors:
        for _ in range(3):
            while True:
                d = rng.standard_normal(3)
                d /= np.linalg.norm(d)
                if d @ ST_BORESIGHT > math.cos(ST_FOV_RAD):
                    break
            out.append(VectorMeasurement(tangential_noise(d, ST_SIGMA, rng), a_true.T @ d, ST_SIGMA, "star"))
    return out


def run(duration_s=300.0, dt=1.0, sensors=("mag", "css"), w0_deg=(2.0, 2.0, 2.0),
        wheel_speed_rad_s=(50.0, -30.0, 80.0), att_err_deg=20.0, rate_err_deg=0.5, seed=1,
        params=None, P0=None, initial_error=None, eclipse=None, outlier_at=None, motor_fn=None,
        mag_attitude_error_fn=None, check_covariance=False, ekf_cls=Ekf):
    """Closed simulation; returns per-step attitude error (deg), rate error (deg/s), NEES, health,
    results of every update and the filter."""
    rng = np.random.default_rng(seed)
    truth = Gyrostat(q_bi=quat_from_axis_angle((0.3, -0.5, 0.8), 1.0), w_bi_sbc=np.radians(w0_deg),
                     wheel_speed_rad_s=wheel_speed_rad_s)
    p = params or EkfParams()
    ekf = ekf_cls(p)
    if initial_error is None:
        axis = rng.standard_normal(3)
        d_att = axis / np.linalg.norm(axis) * att_err_deg * DEG
        d_rate = rate_err_deg * DEG * np.sign(rng.standard_normal(3))
    else:
        d_att, d_rate = initial_error(rng)
    q0 = quat_multiply(quat_conjugate(quat_from_axis_angle(d_att, np.linalg.norm(d_att))), truth.q_bi)
    ekf.initialise(np.array(q0), np.array(truth.w_bi_sbc) - d_rate, P0)
    sw = p.rate_random_walk_rad_s_sqrt_s
    n = int(round(duration_s / dt))
    out = {k: np.empty(n) for k in ("err", "werr", "nees")}
    out["healthy"] = np.empty(n, dtype=bool)
    out["reason"], out["results"], out["outliers"] = [], [], 0
    for k in range(n):
        t = k * dt
        tau_m = np.zeros(3) if motor_fn is None else np.asarray(motor_fn(t), dtype=float)
        hw_mid = np.array(truth.wheel_momentum_sbc()) + 0.5 * dt * tau_m   # mean over the step
        dist = J @ (rng.standard_normal(3) * sw / math.sqrt(dt))
        truth.run(dt, motor_torque_nm=tuple(tau_m), torque_ext_sbc_nm=tuple(dist), dt_s=min(dt, 0.1))
        t1 = t + dt
        a = np.array(quat_to_dcm(truth.q_bi))
        sunlit = eclipse is None or not (eclipse[0] <= t1 < eclipse[1])
        mag_err = None if mag_attitude_error_fn is None else mag_attitude_error_fn(t1)
        ms = measurements(a, t1, rng, sensors, sunlit, mag_err)
        if outlier_at is not None and outlier_at(t1):
            z = ms[-1]
            bo = rotate(z.b_sbc, np.cross(z.b_sbc, rng.standard_normal(3)), 30.0 * DEG)
            ms[-1] = VectorMeasurement(bo, z.r_ref, z.sigma_rad, "outlier")
            out["outliers"] += 1
        ekf.propagate(dt, J, hw_mid, -tau_m)      # wheel-motor reaction on the body
        res = ekf.update(ms)
        out["results"].append(res)
        e = error_vector(truth.q_bi, ekf.q_bi)
        we = np.array(truth.w_bi_sbc) - ekf.w_bi
        x = np.concatenate([e, we])
        pm = ekf.P
        out["err"][k] = np.linalg.norm(e) / DEG
        out["werr"][k] = np.linalg.norm(we) / DEG
        out["nees"][k] = x @ np.linalg.solve(pm, x)
        out["healthy"][k] = ekf.healthy
        out["reason"].append(ekf.health_reason)
        if check_covariance:
            assert np.array_equal(pm, pm.T)
            assert np.linalg.eigvalsh(pm)[0] > 0.0
    out["ekf"] = ekf
    return out


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# ----------------------------------------------------------------------------- linearisation

def test_measurement_jacobian_sign_matches_numerical_derivative():
    """H = [[A r x], 0] against central differences of A(q_true) r, with q_true built from the
    error convention q_true = dq(dtheta) (x) q by the plant's quaternion code."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = np.array(quat_from_axis_angle(rng.standard_normal(3), rng.uniform(0, math.pi)))
        r = rng.standard_normal(3)
        r /= np.linalg.norm(r)
        h = vector_measurement_jacobian(q, r)
        eps = 1e-6
        num = np.zeros((3, 6))
        for i in range(3):
            d = np.zeros(3)
            d[i] = eps
            qp = quat_multiply(quat_from_axis_angle(d, eps), tuple(q))
            qm = quat_multiply(quat_from_axis_angle(-d, eps), tuple(q))
            num[:, i] = (np.array(quat_to_dcm(qp)) @ r - np.array(quat_to_dcm(qm)) @ r) / (2 * eps)
        np.testing.assert_allclose(h, num, atol=1e-8)
        # the filter's own error injection follows the same convention
        d = rng.standard_normal(3) * 0.3
        expected = quat_multiply(quat_from_axis_angle(d, np.linalg.norm(d)), tuple(q))
        np.testing.assert_allclose(np.abs(apply_error(q, d)), np.abs(expected), atol=1e-12)


def test_tangent_innovation_is_exact_for_rotations_normal_to_the_vector():
    """For a truth rotated from the estimate by dtheta normal to b = A_est r (plant code), the
    innovation equals H dtheta exactly, up to 179 deg; an antipodal vector is flagged."""
    rng = np.random.default_rng(3)
    for ang in (1e-4, 0.1, 1.0, 2.5, 179.0 * DEG):
        q = quat_from_axis_angle(rng.standard_normal(3), 1.3)
        r = rng.standard_normal(3)
        r /= np.linalg.norm(r)
        b = np.array(quat_to_dcm(q)) @ r
        d = np.cross(b, rng.standard_normal(3))
        d *= ang / np.linalg.norm(d)
        b_true = np.array(quat_to_dcm(quat_multiply(quat_from_axis_angle(d, ang), q))) @ r
        y, flag = tangent_innovation(b_true[None], b[None])
        np.testing.assert_allclose(y[0], vector_measurement_jacobian(np.array(q), r)[:, :3] @ d,
                                   atol=1e-12)
        assert not flag[0]
    y, flag = tangent_innovation(np.array([[0.0, 0.0, -1.0]]), np.array([[0.0, 0.0, 1.0]]))
    assert flag[0] and not np.any(y)


def test_transition_matrix_matches_numerical_propagation_of_the_gyrostat():
    """Phi over 1 s against finite differences of the plant's nonlinear gyrostat motion (wheels
    spinning, tumbling at 2-4 deg/s); the filter's J and h_w are the whole-body inertia and the
    relative wheel momentum."""
    rng = np.random.default_rng(2)
    w0 = np.radians([2.0, -3.0, 4.0])
    q0 = quat_from_axis_angle(rng.standard_normal(3), 1.0)
    wheels = (300.0, -200.0, 400.0)

    def final(dtheta, dw):
        g = Gyrostat(q_bi=quat_multiply(quat_from_axis_angle(dtheta, np.linalg.norm(dtheta)), q0)
                     if np.any(dtheta) else q0, w_bi_sbc=w0 + dw, wheel_speed_rad_s=wheels)
        g.run(1.0, dt_s=0.01)
        return g

    g0 = Gyrostat(q_bi=q0, w_bi_sbc=w0, wheel_speed_rad_s=wheels)
    hw = np.array(g0.wheel_momentum_sbc())
    phi = transition_matrix(error_dynamics_matrix(w0, J, hw), 1.0)
    nom = final(np.zeros(3), np.zeros(3))
    eps = 1e-6
    num = np.zeros((6, 6))
    for i in range(6):
        d = np.zeros(6)
        d[i] = eps
        g = final(d[:3], d[3:])
        num[:3, i] = error_vector(g.q_bi, nom.q_bi) / eps
        num[3:, i] = (np.array(g.w_bi_sbc) - np.array(nom.w_bi_sbc)) / eps
    np.testing.assert_allclose(phi, num, atol=2e-3 * np.abs(num).max())
    assert np.abs(phi[3:, 3:] - np.eye(3)).max() > 0.01      # the gyroscopic coupling is there


# ----------------------------------------------------------------------------- convergence

def test_converges_with_magnetometer_and_css_while_tumbling():
    r = run(duration_s=400.0, sensors=("mag", "css"))
    assert r["err"][30:].max() < 3.0
    assert r["err"][100:].max() < 2.0
    assert r["err"][200:].max() < 1.0
    assert rms(r["werr"][200:]) < 0.03
    assert r["werr"][200:].max() < 0.1
    assert r["healthy"][10:].all()


@pytest.mark.parametrize("w0_deg", [(2.0, 2.0, 2.0), (0.01, -0.01, 0.005)], ids=["tumbling", "inertial"])
def test_converges_with_star_tracker(w0_deg):
    r = run(duration_s=240.0, sensors=("star",), w0_deg=w0_deg, seed=3)
    assert r["err"][5:60].max() < 0.2
    assert rms(r["err"][60:]) < 0.05
    assert r["err"][60:].max() < 0.1
    assert rms(r["werr"][60:]) < 0.01
    assert r["healthy"].all()


def test_runs_at_10_hz():
    r = run(duration_s=150.0, dt=0.1, sensors=("mag", "css"), seed=4)
    assert r["err"][1000:].max() < 1.0
    assert r["werr"][1000:].max() < 0.05
    assert r["healthy"][100:].all()


def test_consistency_nees_and_nis():
    """Initial errors drawn from P0 (5 deg, 0.2 deg/s per axis), 8 independent runs."""
    s_att, s_rate = 5.0 * DEG, 0.2 * DEG
    p0 = np.diag([s_att ** 2] * 3 + [s_rate ** 2] * 3)

    def draw(rng):
        return rng.standard_normal(3) * s_att, rng.standard_normal(3) * s_rate

    runs = 8
    nees, nis = [], []
    for seed in range(runs):
        r = run(duration_s=250.0, sensors=("mag", "css"), P0=p0, initial_error=draw, seed=100 + seed)
        nees.append(r["nees"][50:].mean())
        nis.extend(z.nis for res in r["results"][50:] for z in res)
    anees = float(np.mean(nees))
    assert 3.3 < anees < 9.6, anees
    assert abs(np.mean(nis) - 2.0) < 0.3


# ----------------------------------------------------------------------------- robustness

def test_gate_rejects_30_deg_outliers_and_counts_them():
    """A 30 deg error on the CSS vector every 7 s after convergence."""
    r = run(duration_s=300.0, sensors=("mag", "css"), seed=5,
            outlier_at=lambda t: t >= 100 and int(round(t)) % 7 == 0)
    ekf = r["ekf"]
    flagged = [z for res in r["results"] for z in res if z.name == "outlier"]
    assert r["outliers"] == len(flagged) > 20
    assert not any(z.accepted for z in flagged)
    assert all(z.nis > CHI2_2DOF_999 for z in flagged)
    n_vectors = sum(len(res) for res in r["results"])
    assert len(flagged) <= ekf.rejected_by_gate <= len(flagged) + 0.005 * n_vectors
    assert ekf.accepted_count + ekf.rejected_by_gate == n_vectors
    assert r["err"][100:].max() < 1.0
    assert r["healthy"][10:].all()


def test_eclipse_magnetometer_only_stays_bounded():
    r = run(duration_s=2000.0, sensors=("mag", "css"), seed=6, eclipse=(400.0, 2000.0),
            check_covariance=True)
    assert r["err"][300:400].max() < 1.0
    assert r["err"][400:].max() < 3.0
    assert r["werr"][400:].max() < 0.1
    assert r["healthy"][10:].all()


def test_health_trips_on_inconsistent_measurements():
    """After 100 s the magnetometer reports a field from an attitude 30 deg away."""
    bad = np.array(quat_to_dcm(quat_from_axis_angle((1.0, 1.0, 0.0), 30.0 * DEG)))
    r = run(duration_s=180.0, sensors=("mag", "css"), seed=7,
            mag_attitude_error_fn=lambda t: bad if t > 100.0 else None)
    assert r["healthy"][20:100].all()
    assert not r["healthy"][140:].any()
    assert set(r["reason"][140:]) == {"nis"}


def test_health_trips_when_covariance_grows_and_recovers_after_reinitialise():
    ekf = Ekf()
    q = np.array([0.1, 0.2, 0.3, 0.9])
    ekf.initialise(q, np.radians([2.0, 2.0, 2.0]), np.diag([1e-6] * 3 + [1e-10] * 3))
    assert ekf.healthy
    reasons = []
    for _ in range(300):                                       # 3000 s without measurements
        ekf.propagate(10.0, J, np.zeros(3), np.zeros(3))
        reasons.append(ekf.health_reason)
    assert reasons[0] == "ok"
    assert reasons[-1] in ("attitude_covariance", "rate_covariance")
    pm = ekf.P
    assert np.linalg.eigvalsh(pm)[0] > 0.0 and np.array_equal(pm, pm.T)
    ekf.initialise(q, np.zeros(3))
    assert ekf.healthy


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0.01, 5.0), st.floats(-9.0, -0.5), st.integers(0, 4),
                          st.floats(-0.2, 0.2)), min_size=5, max_size=40),
       st.integers(0, 2 ** 31 - 1))
def test_covariance_stays_symmetric_positive_definite(steps, seed):
    """Random step lengths, vector sigmas from 1e-9 to 0.3 rad (floored at 1e-6), 0-4 vectors,
    rates up to 11 deg/s, consistent or not: P must stay symmetric positive definite and finite."""
    rng = np.random.default_rng(seed)
    ekf = Ekf()
    ekf.initialise(np.array(quat_from_axis_angle(rng.standard_normal(3), 2.0)), rng.standard_normal(3) * 0.1)
    for dt, log_sigma, nvec, hw in steps:
        ekf.propagate(dt, J, np.full(3, hw * 0.1), rng.standard_normal(3) * 1e-4)
        ms = [VectorMeasurement(rng.standard_normal(3), rng.standard_normal(3), 10.0 ** log_sigma)
              for _ in range(nvec)]
        res = ekf.update(ms)
        assert len(res) == nvec
        pm = ekf.P
        assert np.all(np.isfinite(pm)) and np.array_equal(pm, pm.T)
        assert np.linalg.eigvalsh(pm)[0] > 0.0
        assert abs(np.linalg.norm(ekf.q_bi) - 1.0) < 1e-12


def test_uses_wheel_momentum_and_known_torque():
    """Nearly inertial start, wheels at 300-400 rad/s (h ~ 30 mNms) and a commanded 1 mNm
    sinusoidal wheel torque: body rates swing by degrees per second.  The filter fed the wheel
    momentum and the motor reaction tracks; fed neither, it does not."""
    def motor(t):
        return 1e-3 * np.array([math.sin(2 * math.pi * t / 80.0), math.cos(2 * math.pi * t / 60.0),
                                math.sin(2 * math.pi * t / 50.0 + 1.0)])

    kw = dict(duration_s=200.0, sensors=("star", "mag"), w0_deg=(0.01, 0.0, 0.01),
              wheel_speed_rad_s=(300.0, -350.0, 400.0), motor_fn=motor, seed=8)
    r = run(**kw)
    assert r["werr"][60:].max() < 0.02
    assert rms(r["err"][60:]) < 0.05
    assert r["healthy"].all()

    class Blind(Ekf):                                          # ignores wheels and torque
        def propagate(self, dt, inertia, h_wheels_sbc, torque_sbc):
            super().propagate(dt, inertia, np.zeros(3), np.zeros(3))

    blind = run(ekf_cls=Blind, **kw)
    assert blind["werr"][60:].max() > 5.0 * r["werr"][60:].max()


# ----------------------------------------------------------------------------- interface checks

FLOAT_FIELDS = [f for f in EkfParams.__dataclass_fields__
                if f not in ("max_iterations", "max_substeps", "nis_window", "nis_min_samples")]
INT_FIELDS = ["max_iterations", "max_substeps", "nis_window", "nis_min_samples"]


@pytest.mark.parametrize("name", FLOAT_FIELDS)
@pytest.mark.parametrize("value", [math.nan, -1.0, 0.0, math.inf, "1", True, None])
def test_bad_float_params_name_the_field(name, value):
    if name == "gate_chi2" and value == math.inf:
        assert EkfParams(gate_chi2=math.inf).gate_chi2 == math.inf     # gating off is allowed
        return
    if name in OPTIONAL_STATES and value == 0.0:
        assert getattr(EkfParams(**{name: 0.0}), name) == 0.0     # no torque / dipole / inertia states
        return
    with pytest.raises(ValueError, match=name):
        EkfParams(**{name: value})


@pytest.mark.parametrize("name", INT_FIELDS)
@pytest.mark.parametrize("value", [0, -3, 2.5, math.nan, True])
def test_bad_int_params_name_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        EkfParams(**{name: value})


def test_params_cross_check_and_defaults():
    with pytest.raises(ValueError, match="nis_min_samples"):
        EkfParams(nis_window=5, nis_min_samples=6)
    p = EkfParams()
    assert p.gate_chi2 == pytest.approx(13.8155, abs=1e-4)
    assert p.initial_sigma_attitude_rad == pytest.approx(20 * DEG)


@pytest.mark.parametrize("kw,match", [
    (dict(b_sbc=[math.nan, 0, 1]), "b_sbc"), (dict(b_sbc=[0, 0, 0]), "b_sbc"),
    (dict(r_ref=[1, 2]), "r_ref"), (dict(r_ref=[0, math.inf, 0]), "r_ref"),
    (dict(sigma_rad=0.0), "sigma_rad"), (dict(sigma_rad=math.nan), "sigma_rad"),
    (dict(sigma_rad=-1e-3), "sigma_rad"),
])
def test_vector_measurement_validation(kw, match):
    args = dict(b_sbc=[1, 0, 0], r_ref=[0, 1, 0], sigma_rad=1e-2)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        VectorMeasurement(**args)


def test_propagate_and_update_input_checks():
    ekf = Ekf()
    with pytest.raises(RuntimeError):
        ekf.propagate(1.0, J, np.zeros(3), np.zeros(3))
    with pytest.raises(RuntimeError):
        ekf.update([])
    assert not ekf.healthy and ekf.health_reason == "not_initialised"
    with pytest.raises(ValueError, match="P0"):
        ekf.initialise([0, 0, 0, 1], [0, 0, 0], -np.eye(6))
    with pytest.raises(ValueError, match="w_bi"):
        ekf.initialise([0, 0, 0, 1], [0, math.nan, 0])
    ekf.initialise([0, 0, 0, 2.0], [0, 0, 0])
    np.testing.assert_allclose(ekf.q_bi, [0, 0, 0, 1])
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt"):
            ekf.propagate(bad, J, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="inertia"):
        ekf.propagate(1.0, -J, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="torque_sbc"):
        ekf.propagate(1.0, J, np.zeros(3), [0, math.nan, 0])
    with pytest.raises(ValueError, match="h_wheels_sbc"):
        ekf.propagate(1.0, J, np.zeros(2), np.zeros(3))
    assert ekf.update([]) == []
    res = ekf.update([VectorMeasurement([0, 0, 1], [0, 0, 1], 0.01, "a"),
                      VectorMeasurement([1, 0, 0], [-1, 0, 0], 0.01, "b")])    # b: 180 deg off
    assert [z.name for z in res] == ["a", "b"] and [z.accepted for z in res] == [True, False]
    assert ekf.rejected_by_gate == 1 and ekf.accepted_count == 1


# ----------------------------------------------------------------------------- torque states

def _torqued_run(ekf, torque_at, seconds, seed, field_at=None):
    """The truth under the external torque ``torque_at(t)`` (10 ms Euler steps), the EKF (built by
    the caller) propagated each second (given ``field_at(t)`` when it has dipole states) and updated
    with two star-like vectors at 0.01 deg; the attitude error rms over the second half (rad)."""
    from flightsw.adcs import quaternion as quat
    rng = np.random.default_rng(seed)
    j = np.diag([0.40, 0.45, 0.30])
    q, w = np.array([0.0, 0.0, 0.0, 1.0]), np.radians([0.02, -0.01, 0.03])
    ekf.initialise(q, w, np.diag([1e-8] * 3 + [1e-10] * 3))
    refs = [np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, 0.8])]
    sigma = math.radians(0.01)
    errs = []
    for k in range(seconds):
        for i in range(100):
            w = w + 0.01 * np.linalg.solve(j, torque_at(k + 0.01 * i) - np.cross(w, j @ w))
            q = quat.propagate(q, w, 0.01)
        ekf.propagate(1.0, j, np.zeros(3), np.zeros(3), None if field_at is None else field_at(k + 0.5))
        ekf.update([VectorMeasurement(quat.to_dcm(q) @ r + rng.normal(0.0, sigma, 3), r, sigma) for r in refs])
        if k > seconds // 2:
            errs.append(quat.angle_rad(quat.error(ekf.q_bi, q)))
    return float(np.sqrt(np.mean(np.square(errs))))


def _constant_torque_run(torque_noise, seconds=900, seed=5):
    """A body under an unmodelled constant torque."""
    tau = np.array([4e-7, -3e-7, 2e-7])
    ekf = Ekf(EkfParams(rate_random_walk_rad_s_sqrt_s=1e-6, torque_random_walk_nm_sqrt_s=torque_noise))
    return ekf, tau, _torqued_run(ekf, lambda t: tau, seconds, seed)


# ----------------------------------------------------------------------------- residual dipole states

def _dipole_run(dipole_noise, seconds=1200, seed=6):
    """A body under a residual dipole's torque m x B, the field turning in body axes once in 600 s
    (as along an orbit); torque states on in both runs."""
    m = np.array([0.02, -0.015, 0.01])

    def field(t):
        a = 2 * math.pi * t / 600.0
        return 30e-6 * np.array([math.cos(a), math.sin(a) * 0.8, math.sin(a) * 0.6])
    ekf = Ekf(EkfParams(rate_random_walk_rad_s_sqrt_s=1e-6, torque_random_walk_nm_sqrt_s=2e-9,
                        dipole_random_walk_am2_sqrt_s=dipole_noise))
    return ekf, m, _torqued_run(ekf, lambda t: np.cross(m, field(t)), seconds, seed, field)


@pytest.mark.parametrize("run, noise, sizes, estimate", [
    (_constant_torque_run, 2e-9, (6, 9), "torque_bias_nm"),
    (_dipole_run, 1e-6, (9, 12), "residual_dipole_am2"),
], ids=["torque_states_remove_a_constant_torques_attitude_bias", "dipole_states_beat_free_torque_states"])
def test_disturbance_states_learn_their_cause(run, noise, sizes, estimate):
    """The states (random walk ``noise``) learn the run's torque or dipole to 20 % and cut the
    attitude error by 30 % against the same run without them (error states ``sizes`` without, with)."""
    learnt, truth, err_with = run(noise)
    without, _, err_without = run(0.0)
    assert without.P.shape == (sizes[0],) * 2 and learnt.P.shape == (sizes[1],) * 2
    assert np.allclose(getattr(learnt, estimate), truth, atol=0.2 * np.abs(truth).max())
    assert not getattr(without, estimate).any()
    assert err_with < 0.7 * err_without


def test_dipole_states_need_the_field():
    ekf = Ekf(EkfParams(dipole_random_walk_am2_sqrt_s=1e-6))
    ekf.initialise([0, 0, 0, 1], np.zeros(3))
    assert ekf.has_dipole_states and not Ekf().has_dipole_states
    with pytest.raises(ValueError, match="field_sbc_t"):
        ekf.propagate(1.0, np.diag([0.4, 0.45, 0.3]), np.zeros(3), np.zeros(3))



# ----------------------------------------------------------------------------- inertia states

def _slew_run(inertia_noise, seconds=320, seed=7):
    """A body whose principal moments are 5 % above the filter's model on X and Y and 4 % below on
    Z, slewed by its wheels to 0.8 deg/s about Y in 20 s, held, stopped, then about X and Z (an
    imaging window's approach), under the quiet pointing rate noise 1e-7 and two star-like vectors
    at 0.01 deg a second.  Returns the attitude error per second (arcsec), whether the filter stayed
    healthy throughout, and the filter."""
    from flightsw.adcs import quaternion as quat
    rng = np.random.default_rng(seed)
    j_model = np.diag([0.40, 0.45, 0.30])
    j_true = j_model @ np.diag([1.05, 1.05, 0.96])
    rate = math.radians(0.8) / 20.0                      # rad/s^2 for 20 s: 0.8 deg/s

    def motor(t):                                        # wheel motor torques; the body gets -motor
        u = np.zeros(3)
        for axis, start in ((1, 30), (0, 130), (2, 130)):
            if start <= t < start + 20:
                u[axis] = j_model[axis, axis] * rate
            elif start + 80 <= t < start + 100:
                u[axis] = -j_model[axis, axis] * rate
        return u
    q, w, hw = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3)
    ekf = Ekf(EkfParams(rate_random_walk_rad_s_sqrt_s=1e-7, inertia_random_walk_sqrt_s=inertia_noise))
    ekf.initialise(q, w, np.diag([1e-9] * 3 + [1e-12] * 3))
    refs = [np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, 0.8])]
    sigma = math.radians(0.01)
    errs, healthy = [], True
    for k in range(seconds):
        tau = motor(k)
        h_start = hw.copy()
        for _ in range(100):
            w = w + 0.01 * np.linalg.solve(j_true, -tau - np.cross(w, j_true @ w + hw))
            hw = hw + 0.01 * tau
            q = quat.propagate(q, w, 0.01)
        ekf.propagate(1.0, j_model, 0.5 * (h_start + hw), -tau)
        ekf.update([VectorMeasurement(quat.to_dcm(q) @ r + rng.normal(0.0, sigma, 3), r, sigma) for r in refs])
        errs.append(quat.angle_rad(quat.error(ekf.q_bi, q)) * 206264.8)
        healthy = healthy and ekf.healthy
    return np.array(errs), healthy, ekf


def test_inertia_states_learn_the_moments_in_a_slew_and_keep_a_quiet_filter_on_track():
    err_without, healthy_without, plain = _slew_run(0.0)
    err_with, healthy_with, ekf = _slew_run(1e-6)
    assert plain.P.shape == (6, 6) and ekf.P.shape == (9, 9) and ekf.has_inertia_states
    assert not healthy_without or err_without.max() > 300.0      # the campaign's SAFE entries
    assert healthy_with and err_with.max() < 0.2 * err_without.max()
    assert np.allclose(ekf.inertia_error, [0.05, 0.05, -0.04], atol=0.01)
    assert not plain.inertia_error.any()
    quiet = np.r_[err_with[:30], err_with[260:]]                 # before and after the slews
    assert np.sqrt(np.mean(quiet ** 2)) < 30.0


def test_inertia_columns_of_f_match_a_numerical_derivative_of_eulers_equation():
    j = np.diag([0.40, 0.45, 0.30])
    w, hw, tq = np.radians([0.3, -0.8, 0.5]), np.array([0.01, -0.02, 0.015]), np.array([2e-4, -1e-4, 3e-4])

    def accel(e):
        je = j + np.diag(np.diag(j) * e)
        return np.linalg.solve(je, tq - np.cross(w, je @ w + hw))
    f = error_dynamics_matrix(w, j, hw, None, False, None, np.diag(j), tq)
    assert f.shape == (9, 9)
    for i in range(3):
        de = np.zeros(3)
        de[i] = 1e-6
        assert np.allclose(f[3:6, 6 + i], (accel(de) - accel(-de)) / 2e-6, rtol=1e-5, atol=1e-12)
