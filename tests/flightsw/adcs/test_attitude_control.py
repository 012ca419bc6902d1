"""Quaternion feedback: the law and its signs, the rate, torque and speed limits, wheel speed commands,
and closed loops on the plant's gyrostat (slews at 1 Hz and 10 Hz, tracking a turning target)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control.attitude_control import (
    RPM_PER_RAD_S, AttitudeControlParams, QuaternionFeedback, control_torque, limit_torque,
    wheel_momentum_sbc, wheel_speed_command,
)
from plant.dynamics import Gyrostat

P = AttitudeControlParams()
J = np.diag([0.40, 0.45, 0.30])
vec = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3).map(np.array)


def test_gains_and_settling_time():
    assert P.kp == pytest.approx(2 * 0.15 ** 2) and P.kd == pytest.approx(2 * 0.8 * 0.15)
    ts = 4.0 / (P.damping_ratio * P.natural_frequency_rad_s)
    assert 20.0 < ts < 60.0                                    # "a few tens of seconds"
    f = AttitudeControlParams.fine_pointing_10hz()
    assert f.period_s == 0.1 and 4.0 / (f.damping_ratio * f.natural_frequency_rad_s) < ts
    assert AttitudeControlParams.fine_pointing_10hz(damping_ratio=1.0).damping_ratio == 1.0


def test_restoring_sign():
    # body turned +1 deg about X from the target: the torque turns it back (negative X)
    q_bi = quat.from_axis_angle(np.array([1.0, 0, 0]), math.radians(1.0))
    n, limited, angle = control_torque(q_bi, np.zeros(3), [0, 0, 0, 1], np.zeros(3), np.zeros(3), P)
    assert n[0] < 0 and abs(n[1]) < 1e-15 and abs(n[2]) < 1e-15 and not limited
    assert angle == pytest.approx(math.radians(1.0))
    # e = sin(phi/2) axis: N = -Kp J e
    assert n[0] == pytest.approx(-P.kp * 0.40 * math.sin(math.radians(0.5)))
    # moving away from the target is resisted too
    n, _, _ = control_torque([0, 0, 0, 1], [0.0, 0.0, 0.01], [0, 0, 0, 1], np.zeros(3), np.zeros(3), P)
    assert n[2] == pytest.approx(-P.kd * 0.30 * 0.01)
    # the wheels absorb -N
    cmd = QuaternionFeedback().update(q_bi, np.zeros(3), [0, 0, 0, 1], np.zeros(3))
    assert np.allclose(cmd.wheel_torque_nm, -cmd.body_torque_nm)


@settings(max_examples=200, deadline=None)
@given(vec, st.floats(0.0, 0.3), vec, vec, vec, vec)
def test_law_is_wie_in_the_linear_region(axis, angle, w, wt, h, target_axis):
    if np.linalg.norm(axis) < 1e-3 or np.linalg.norm(target_axis) < 1e-3:
        return
    q_ti = quat.from_axis_angle(target_axis, 1.0)
    q_bi = quat.multiply(quat.from_axis_angle(axis, angle), q_ti)        # q_bt (x) q_ti
    w, wt, h = 0.01 * w, 0.001 * wt, 0.03 * h
    n, limited, _ = control_torque(q_bi, w, q_ti, wt, h, P)
    q_e = quat.error(q_ti, q_bi)
    e = q_e[:3]
    if np.linalg.norm(P.kp / P.kd * e) >= P.max_slew_rate_rad_s:
        assert limited
        return
    a_bt = quat.to_dcm(q_e)
    w_t = a_bt @ wt
    w_e = w - w_t
    expect = -P.kp * J @ e - P.kd * J @ w_e + np.cross(w, J @ w + h) - J @ np.cross(w_e, w_t)
    assert not limited and np.allclose(n, expect, atol=1e-15)


def test_rate_limit_holds_the_eigenaxis_rate():
    # 60 deg away about Z, already turning back at exactly w_max about the eigenaxis: no correction
    q_bi = quat.from_axis_angle(np.array([0, 0, 1.0]), math.radians(60.0))
    w = np.array([0.0, 0.0, -P.max_slew_rate_rad_s])
    n, limited, _ = control_torque(q_bi, w, [0, 0, 0, 1], np.zeros(3), np.zeros(3), P)
    assert limited and np.allclose(n, np.cross(w, J @ w), atol=1e-15)
    # faster than w_max: braked
    n, _, _ = control_torque(q_bi, 1.5 * w, [0, 0, 0, 1], np.zeros(3), np.zeros(3), P)
    assert n[2] > 0


@settings(max_examples=200, deadline=None)
@given(vec)
def test_torque_limit_scales_and_keeps_the_direction(v):
    n = 0.02 * v
    n_lim, tau, scale = limit_torque(n, P)
    assert np.max(np.abs(tau)) <= P.max_wheel_torque_nm * (1 + 1e-12)
    assert np.allclose(n_lim, scale * n) and np.allclose(tau, -n_lim)
    assert scale == 1.0 or np.max(np.abs(tau)) == pytest.approx(P.max_wheel_torque_nm)


def test_wheel_speed_command():
    om = np.array([100.0, -200.0, 600.0])                    # rad/s
    tau = np.array([5e-3, -5e-3, 5e-3])
    ref, sat = wheel_speed_command(om, tau, P)
    # w_ref = w + tau T / Iw: 5 mNm for 1 s changes an 88.1e-6 kg m^2 rotor by 56.75 rad/s
    assert ref[:2] == pytest.approx((om[:2] + tau[:2] / 88.1e-6) * RPM_PER_RAD_S)
    assert (om[1] + tau[1] / 88.1e-6) * RPM_PER_RAD_S == pytest.approx(-1909.8 - 541.9, abs=0.5)
    assert sat == (False, False, True) and ref[2] == 6000.0  # 6271 rpm asked, clipped, flagged
    ref10, _ = wheel_speed_command(om, tau, AttitudeControlParams.fine_pointing_10hz())
    assert ref10[0] == pytest.approx((100.0 + 0.1 * 5e-3 / 88.1e-6) * RPM_PER_RAD_S)
    assert wheel_momentum_sbc([1000.0, 0, 0]) == pytest.approx([0.0881, 0, 0])


@pytest.mark.parametrize("field, value", [("natural_frequency_rad_s", math.nan), ("damping_ratio", 0.0),
                                          ("max_slew_rate_rad_s", -1.0), ("max_wheel_torque_nm", math.inf),
                                          ("period_s", 0.0), ("wheel_inertia_kgm2", -1.0),
                                          ("inertia_sbc_kgm2", ((1, 0, 0), (0, -1, 0), (0, 0, 1))),
                                          ("wheel_axes_sbc", ((1, 0, 0), (1, 0, 0), (0, 0, 1))),
                                          ("natural_frequency_rad_s", 1.0)])
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        AttitudeControlParams(**{field: value})


def test_bad_inputs_raise():
    c = QuaternionFeedback()
    with pytest.raises(ValueError, match="w_bi_sbc"):
        c.update([0, 0, 0, 1], [math.nan, 0, 0], [0, 0, 0, 1], np.zeros(3))
    with pytest.raises(ValueError, match="q_ti"):
        c.update([0, 0, 0, 1], np.zeros(3), [0, 0, 0, 0], np.zeros(3))


# ----------------------------------------------------------------------------- closed loops

def run(params, q_target, seconds, wheel_rad_s=(0.0, 0.0, 0.0), w_target=None, sub_steps=None):
    """Perfect knowledge; the wheel motor torque is held over each control period (an ideal speed
    loop realises w_ref = w + tau T / Iw exactly this way).  Returns per sub-step: t, error (deg),
    |w_e| (deg/s), max |tau| (Nm), torque saturated."""
    g = Gyrostat(wheel_speed_rad_s=wheel_rad_s)
    c = QuaternionFeedback(params)
    sub = sub_steps or max(1, round(params.period_s / 0.1))
    dt = params.period_s / sub
    w_t = np.zeros(3) if w_target is None else np.asarray(w_target, float)
    q_t = np.asarray(q_target, float)
    out = []
    for _ in range(round(seconds / params.period_s)):
        cmd = c.update(g.q_bi, g.w_bi_sbc, q_t, w_t, wheel_speed_rad_s=g.wheel_speed_rad_s)
        for _ in range(sub):
            g.step(motor_torque_nm=tuple(cmd.wheel_torque_nm), dt_s=dt)
            q_t = quat.propagate(q_t, w_t, dt)
            q_e = quat.error(q_t, np.array(g.q_bi))
            w_e = np.array(g.w_bi_sbc) - quat.to_dcm(q_e) @ w_t
            out.append((g.t_s, math.degrees(quat.angle_rad(q_e)), math.degrees(np.linalg.norm(w_e)),
                        np.max(np.abs(cmd.wheel_torque_nm)), cmd.torque_saturated))
    return np.array(out)


def settle_time(h, tol_deg):
    above = np.nonzero(h[:, 1] >= tol_deg)[0]
    return h[above[-1], 0] if len(above) else 0.0


def test_slew_30_deg_settles_rate_limited():
    """(ii) 30 deg about [1, 2, 3] at 1 Hz: measured settle below 0.01 deg at 59 s, peak 1.81 deg/s."""
    q_t = quat.from_axis_angle(np.array([1.0, 2.0, 3.0]), math.radians(30.0))
    h = run(P, q_t, 150.0)
    ts = settle_time(h, 0.01)
    print(f"30 deg slew (1 Hz): below 0.01 deg from {ts:.1f} s, below 1 deg from {settle_time(h, 1.0):.1f} s, "
          f"peak rate {h[:, 2].max():.3f} deg/s, peak wheel torque {h[:, 3].max() * 1e3:.2f} mNm")
    assert ts < 100.0 and h[-1, 1] < 0.01
    assert h[:, 2].max() <= 2.0
    assert h[:, 3].max() <= 5e-3 * (1 + 1e-12)


def test_slew_90_deg_reaches_and_respects_the_rate_limit():
    q_t = quat.from_axis_angle(np.array([1.0, -1.0, 0.5]), math.radians(90.0))
    h = run(P, q_t, 200.0)
    print(f"90 deg slew (1 Hz): below 0.01 deg from {settle_time(h, 0.01):.1f} s, peak rate {h[:, 2].max():.4f} deg/s")
    assert 1.95 <= h[:, 2].max() <= 2.0
    assert settle_time(h, 0.01) < 150.0


def test_slew_with_torque_saturation_and_spinning_wheels():
    """1 mNm torque limit (saturating) and wheels at about 2000 rpm (gyroscopic coupling)."""
    p = AttitudeControlParams(max_wheel_torque_nm=1e-3)
    q_t = quat.from_axis_angle(np.array([0.0, 1.0, -1.0]), math.radians(30.0))
    h = run(p, q_t, 200.0, wheel_rad_s=(210.0, -210.0, 210.0))
    print(f"30 deg slew, 1 mNm, wheels spinning: below 0.01 deg from {settle_time(h, 0.01):.1f} s")
    assert h[:, 4].any()                                     # the limit was active
    assert h[:, 3].max() <= 1e-3 * (1 + 1e-12)
    assert h[:, 2].max() <= 2.0 and h[-1, 1] < 0.01


def test_slew_at_10_hz():
    p = AttitudeControlParams.fine_pointing_10hz()
    q_t = quat.from_axis_angle(np.array([1.0, 2.0, 3.0]), math.radians(30.0))
    h = run(p, q_t, 80.0)
    print(f"30 deg slew (10 Hz): below 0.01 deg from {settle_time(h, 0.01):.1f} s, peak {h[:, 2].max():.3f} deg/s")
    assert settle_time(h, 0.01) < 60.0 and h[:, 2].max() <= 2.0


def test_tracks_a_turning_target():
    # a target turning at the orbit rate about -Y (the ORC), 0.5 deg off at the start
    w_o = 1.108e-3
    q_t = quat.from_axis_angle(np.array([1.0, 0.0, 1.0]), math.radians(0.5))
    h = run(P, q_t, 200.0, w_target=[0.0, -w_o, 0.0], wheel_rad_s=(0.0, 300.0, 0.0))
    assert h[-500:, 1].max() < 1e-4                           # below 0.36 arcsec
    assert h[-1, 2] < 1e-5


def test_disturbance_cancellation_removes_the_steady_offset():
    """A constant 1 uN m external torque: the PD law alone holds an offset of about
    tau / (Kp J) (here ~ 5-7 arcsec per axis); told the torque (``disturbance_nm``) the wheels take
    it and the offset goes (perfect knowledge, 10 Hz)."""
    tau = np.array([1e-6, -1e-6, 0.8e-6])
    p = AttitudeControlParams.fine_pointing_10hz()

    def final_error_arcsec(disturbance):
        g = Gyrostat()
        c = QuaternionFeedback(p)
        q_t = np.array([0.0, 0.0, 0.0, 1.0])
        for _ in range(1500):                                   # 150 s
            cmd = c.update(g.q_bi, g.w_bi_sbc, q_t, np.zeros(3), wheel_speed_rad_s=g.wheel_speed_rad_s,
                           disturbance_nm=disturbance)
            g.step(motor_torque_nm=tuple(cmd.wheel_torque_nm), torque_ext_sbc_nm=tuple(tau), dt_s=0.1)
        return math.degrees(quat.angle_rad(quat.error(q_t, np.array(g.q_bi)))) * 3600.0
    offset = final_error_arcsec(None)
    expected = math.degrees(np.linalg.norm(2 * tau / (p.kp * np.diag(J)))) * 3600.0   # phi = 2 e
    assert 0.7 * expected < offset < 1.3 * expected
    assert final_error_arcsec(tau) < 0.05 * offset
