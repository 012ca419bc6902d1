"""Tests of plant.dynamics: conservation, stability, momentum exchange, an independent reference."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from plant.dynamics import DEFAULT_STEP_S, Gyrostat, GyrostatParameters
from plant.quaternion import (
    dcm_to_quat,
    mat_t_vec,
    mat_vec,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_to_dcm,
)
from plant.wheel_disturbances import WheelDisturbanceConfig

DEG = math.pi / 180.0
ORBIT_S = 5671.0  # docs/reference.md: orbit period


def _rel(a, b) -> float:
    return math.dist(a, b) / math.hypot(*b)


# ------------------------------------------------------------------ quaternion helpers

unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.tuples(unit, unit, unit, unit).filter(lambda q: sum(x * x for x in q) > 1e-3),
       st.tuples(unit, unit, unit, unit).filter(lambda q: sum(x * x for x in q) > 1e-3))
def test_quaternion_product_composes_dcms(p, q):
    n = lambda v: tuple(x / math.sqrt(sum(y * y for y in v)) for x in v)  # noqa: E731
    p, q = n(p), n(q)
    lhs = np.array(quat_to_dcm(quat_multiply(p, q)))
    rhs = np.array(quat_to_dcm(p)) @ np.array(quat_to_dcm(q))
    assert np.allclose(lhs, rhs, atol=1e-12)
    a = np.array(quat_to_dcm(p))
    assert np.allclose(a @ a.T, np.eye(3), atol=1e-12) and np.linalg.det(a) == pytest.approx(1.0)
    back = dcm_to_quat(quat_to_dcm(p))
    assert min(math.dist(back, p), math.dist(back, tuple(-x for x in p))) < 1e-12
    assert np.allclose(quat_to_dcm(quat_conjugate(p)), a.T, atol=1e-12)


def test_dcm_maps_inertial_to_body_and_kinematics_sign():
    # body rotated +30 deg about Z: the inertial X axis appears at -30 deg in body axes
    q = quat_from_axis_angle((0.0, 0.0, 1.0), 30 * DEG)
    v_b = mat_vec(quat_to_dcm(q), (1.0, 0.0, 0.0))
    assert v_b == pytest.approx((math.cos(30 * DEG), -math.sin(30 * DEG), 0.0), abs=1e-15)
    # integrating a constant body rate about Z for 1 s reaches the same attitude
    g = Gyrostat(w_bi_sbc=(0.0, 0.0, 30 * DEG))
    g.run(1.0)
    assert g.q_bi == pytest.approx(list(q), abs=1e-9)


# ------------------------------------------------------------------ conservation (requirement)

def test_torque_free_conservation_one_orbit_default_step():
    assert DEFAULT_STEP_S > 0 and round(DEFAULT_STEP_S / 0.005, 9) % 1 == 0  # multiple of 5 ms
    g = Gyrostat(w_bi_sbc=(2 * DEG, 2 * DEG, 2 * DEG), wheel_speed_rad_s=(300.0, -400.0, 500.0),
                 q_bi=quat_from_axis_angle((1.0, 2.0, 3.0), 1.0))
    h0, e0 = g.angular_momentum_inertial(), g.kinetic_energy_j()
    w0 = list(g.w_bi_sbc)
    g.run(ORBIT_S)
    assert g.t_s == pytest.approx(ORBIT_S)
    assert _rel(g.angular_momentum_inertial(), h0) < 1e-9
    assert abs(g.kinetic_energy_j() - e0) / e0 < 1e-9
    assert math.dist(g.w_bi_sbc, w0) > 1e-3  # the body did move: the test is not vacuous
    assert abs(math.sqrt(sum(x * x for x in g.q_bi)) - 1.0) < 1e-15


def test_coarse_step_violates_requirement():
    """The conservation check can fail: at 0.4 s the same case drifts well above 1e-9."""
    g = Gyrostat(GyrostatParameters(step_s=0.4), w_bi_sbc=(2 * DEG, 2 * DEG, 2 * DEG),
                 wheel_speed_rad_s=(300.0, -400.0, 500.0))
    h0 = g.angular_momentum_inertial()
    g.run(ORBIT_S / 2)
    assert _rel(g.angular_momentum_inertial(), h0) > 1e-9


# ------------------------------------------------------------------ rigid-body physics

def _spin(axis: int, duration_s: float) -> float:
    """Smallest cosine between the rate and its initial axis over the run (1 = stays put)."""
    w = [1e-3, 1e-3, 1e-3]
    w[axis] = 0.3
    g = Gyrostat(w_bi_sbc=w)
    worst = 1.0
    for _ in range(int(duration_s / 0.1)):
        g.step(dt_s=0.1)
        worst = min(worst, g.w_bi_sbc[axis] / math.hypot(*g.w_bi_sbc))
    return worst


def test_major_and_minor_axis_spins_are_stable_intermediate_tumbles():
    # diag(0.40, 0.45, 0.30): Y major, Z minor, X intermediate
    assert _spin(1, 200.0) > 0.999
    assert _spin(2, 200.0) > 0.999
    assert _spin(0, 200.0) < 0.0  # the spin axis turns over


def test_wheel_torque_exchanges_momentum_with_body():
    g = Gyrostat()
    jeff_zz = g.params.effective_inertia_sbc_kgm2()[2][2]
    iw = g.params.wheel_inertia_kgm2[2]
    tau, t = 1e-3, 10.0
    g.run(t, motor_torque_nm=(0.0, 0.0, tau))
    assert g.angular_momentum_inertial() == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)
    assert g.w_bi_sbc[2] == pytest.approx(-tau * t / jeff_zz, rel=1e-12)
    om = tau * t / iw + tau * t / jeff_zz  # relative to a counter-rotating body
    assert g.wheel_speed_rad_s[2] == pytest.approx(om, rel=1e-12)
    assert g.wheel_angle_rad[2] == pytest.approx((0.5 * om * t) % (2 * math.pi), abs=1e-9)
    # a spinning body with all wheels torqued: total inertial momentum still conserved
    g = Gyrostat(w_bi_sbc=(0.02, -0.03, 0.01), wheel_speed_rad_s=(100.0, 200.0, -50.0))
    h0 = g.angular_momentum_inertial()
    e0 = g.kinetic_energy_j()
    g.run(20.0, motor_torque_nm=(0.5e-3, -0.3e-3, 0.4e-3))
    assert _rel(g.angular_momentum_inertial(), h0) < 1e-11
    assert abs(g.kinetic_energy_j() - e0) > 1e-6 * e0  # the motors did work


def test_external_torque_callback_fixed_in_inertial_frame():
    tau_i = (1e-5, -2e-5, 3e-5)

    def fn(t, q, w):
        return mat_vec(quat_to_dcm(q), tau_i)

    g = Gyrostat(w_bi_sbc=(0.05, 0.02, -0.04), wheel_speed_rad_s=(50.0, 0.0, 120.0))
    h0 = g.angular_momentum_inertial()
    g.run(50.0, torque_ext_fn=fn)
    expect = tuple(h + 50.0 * t for h, t in zip(h0, tau_i))
    assert _rel(g.angular_momentum_inertial(), expect) < 1e-10
    # the same torque given per step (held) is not the same as evaluated per stage, but close
    g2 = Gyrostat(w_bi_sbc=(0.05, 0.02, -0.04), wheel_speed_rad_s=(50.0, 0.0, 120.0))
    for _ in range(1000):
        g2.step(torque_ext_sbc_nm=fn(g2.t_s, tuple(g2.q_bi), tuple(g2.w_bi_sbc)))
    assert _rel(g2.angular_momentum_inertial(), expect) < 1e-2


# ------------------------------------------------------------------ independent reference

def _reference_run(j, axes, iw, q, w, om, th, tau_m, tau_e, h, n):
    """Mass-matrix form, numpy RK4, state (w, Omega, q, theta): an independent formulation.

    [[J, A Iw], [Iw A^T, Iw]] [dw; dOmega] = [tau_e - w x (J w + A Iw Omega); tau_m]
    """
    J, A, Iw = np.array(j), np.array(axes).T, np.diag(iw)
    M = np.block([[J, A @ Iw], [Iw @ A.T, Iw]])

    def f(y):
        w, om, q = y[0:3], y[3:6], y[6:10]
        H = J @ w + A @ Iw @ om
        acc = np.linalg.solve(M, np.concatenate([np.asarray(tau_e) - np.cross(w, H), tau_m]))
        e, s = q[:3], q[3]
        dq = np.concatenate([0.5 * (s * w - np.cross(w, e)), [-0.5 * w @ e]])
        return np.concatenate([acc, dq, om])

    y = np.concatenate([w, om, q, th]).astype(float)
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        y[6:10] /= np.linalg.norm(y[6:10])
    return y


def test_matches_independent_mass_matrix_reference_general_geometry():
    # non-diagonal inertia, skewed (non-orthogonal) wheel axes, unequal rotors
    j = ((0.40, 0.01, -0.02), (0.01, 0.45, 0.015), (-0.02, 0.015, 0.30))
    s = 1 / math.sqrt(3)
    axes = ((1.0, 0.0, 0.0), (s, s, s), (0.0, 0.6, 0.8))
    iw = (88.1e-6, 70e-6, 100e-6)
    p = GyrostatParameters(inertia_sbc_kgm2=j, wheel_axes_sbc=axes, wheel_inertia_kgm2=iw)
    x0 = dict(q_bi=quat_from_axis_angle((0.3, -1.0, 0.5), 0.7), w_bi_sbc=(0.03, -0.02, 0.05),
              wheel_speed_rad_s=(150.0, -300.0, 420.0), wheel_angle_rad=(0.1, 2.0, 4.0))
    g = Gyrostat(p, **x0)
    tau_m, tau_e = (1e-3, -2e-3, 0.5e-3), (2e-6, -1e-6, 3e-6)
    g.run(20.0, motor_torque_nm=tau_m, torque_ext_sbc_nm=tau_e)
    y = _reference_run(j, axes, iw, x0["q_bi"], x0["w_bi_sbc"], x0["wheel_speed_rad_s"],
                       x0["wheel_angle_rad"], tau_m, tau_e, 0.01, 2000)
    assert np.allclose(g.w_bi_sbc, y[0:3], rtol=0, atol=1e-10)
    assert np.allclose(g.wheel_speed_rad_s, y[3:6], rtol=1e-11, atol=0)
    assert min(math.dist(g.q_bi, y[6:10]), math.dist(g.q_bi, -y[6:10])) < 1e-9
    dth = (np.array(g.wheel_angle_rad) - y[10:13] + math.pi) % (2 * math.pi) - math.pi
    assert np.all(np.abs(dth) < 1e-8)
    assert all(0.0 <= a < 2 * math.pi for a in g.wheel_angle_rad)


# ------------------------------------------------------------------ sub-stepping

def test_substeps_only_when_forcing_enabled():
    g = Gyrostat(wheel_speed_rad_s=(0.0, 0.0, 418.8))
    g.step()
    assert g.substeps_last == 1
    on = GyrostatParameters(wheel_disturbances=WheelDisturbanceConfig(static_imbalance_enabled=True))
    g = Gyrostat(on, wheel_speed_rad_s=(0.0, 0.0, 418.8))
    g.step()
    assert g.substeps_last == math.ceil(418.8 * 0.05 / 0.4)
    rip = GyrostatParameters(wheel_disturbances=WheelDisturbanceConfig(torque_ripple_enabled=True))
    assert Gyrostat(rip, wheel_speed_rad_s=(0.0, -418.8, 0.0)).substeps_for(0.05) == \
        math.ceil(6 * 418.8 * 0.05 / 0.4)


def test_forced_integrator_agrees_with_fast_path_when_forcing_is_zero():
    cfg = WheelDisturbanceConfig(static_imbalance_enabled=True, static_imbalance_kgm=0.0)
    x0 = dict(w_bi_sbc=(0.03, -0.02, 0.05), wheel_speed_rad_s=(15.0, -30.0, 42.0))
    a = Gyrostat(GyrostatParameters(wheel_disturbances=cfg), **x0)
    b = Gyrostat(**x0)
    for _ in range(100):
        a.step((1e-3, 0.0, -1e-3), (1e-6, 0.0, 0.0))
        b.step((1e-3, 0.0, -1e-3), (1e-6, 0.0, 0.0))
    assert a.substeps_last > 1
    assert np.allclose(a.w_bi_sbc, b.w_bi_sbc, atol=1e-12)
    assert np.allclose(a.wheel_speed_rad_s, b.wheel_speed_rad_s, atol=1e-9)
    assert np.allclose(a.q_bi, b.q_bi, atol=1e-11)
    assert np.allclose(a.wheel_angle_rad, b.wheel_angle_rad, atol=1e-9)


# ------------------------------------------------------------------ parameter checks

@pytest.mark.parametrize("kwargs, name", [
    (dict(inertia_sbc_kgm2=((-0.4, 0, 0), (0, 0.45, 0), (0, 0, 0.3))), "inertia_sbc_kgm2"),
    (dict(inertia_sbc_kgm2=((0.4, 0, 0), (0, float("nan"), 0), (0, 0, 0.3))), "inertia_sbc_kgm2"),
    (dict(inertia_sbc_kgm2=((0.4, 0.1, 0), (0, 0.45, 0), (0, 0, 0.3))), "inertia_sbc_kgm2"),
    (dict(wheel_axes_sbc=((1, 0, 0), (0, 2, 0), (0, 0, 1))), "wheel_axes_sbc"),
    (dict(wheel_inertia_kgm2=(88e-6, -1e-6, 88e-6)), "wheel_inertia_kgm2"),
    (dict(step_s=0.0), "step_s"),
    (dict(max_wheel_angle_per_substep_rad=float("nan")), "max_wheel_angle_per_substep_rad"),
])
def test_bad_parameters_raise_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GyrostatParameters(**kwargs)


def test_bad_state_raises():
    with pytest.raises(ValueError, match="w_bi_sbc"):
        Gyrostat(w_bi_sbc=(0.0, float("inf"), 0.0))
    with pytest.raises(ValueError, match="quaternion"):
        Gyrostat(q_bi=(0.0, 0.0, 0.0, 0.0))


def test_wheel_momentum_helpers_consistent():
    g = Gyrostat(w_bi_sbc=(0.01, 0.02, 0.03), wheel_speed_rad_s=(100.0, 200.0, 300.0),
                 q_bi=quat_from_axis_angle((0, 1, 0), 0.5))
    hb = g.angular_momentum_sbc()
    assert mat_t_vec(g.dcm_bi(), hb) == pytest.approx(g.angular_momentum_inertial(), rel=1e-14)
    assert g.wheel_momentum_sbc() == pytest.approx((88.1e-6 * 100, 88.1e-6 * 200, 88.1e-6 * 300))


# ------------------------------------------------------------------ step-mean wheel forcing

def _forced_pair(cfg: WheelDisturbanceConfig, speeds, positions=None, motor=(0.0, 0.0, 0.0), seconds=1.0):
    """Body rates at 50 ms boundaries: resolved sub-steps against the step-mean forcing."""
    kw = {} if positions is None else {"wheel_positions_sbc_m": positions}
    res = Gyrostat(GyrostatParameters(wheel_disturbances=cfg, **kw), wheel_speed_rad_s=speeds)
    avg = Gyrostat(GyrostatParameters(wheel_disturbances=cfg, resolve_wheel_forcing=False, **kw),
                   wheel_speed_rad_s=speeds)
    wr, wa = [], []
    for _ in range(round(seconds / 0.05)):
        res.step(motor)
        avg.step(motor)
        wr.append(list(res.w_bi_sbc))
        wa.append(list(avg.w_bi_sbc))
    assert avg.substeps_last == 1 and res.substeps_last > 10
    return np.array(wr), np.array(wa)


@pytest.mark.parametrize("source", ["static", "dynamic", "ripple"])
def test_step_mean_forcing_gives_the_resolved_body_rate_at_step_boundaries(source):
    # 418.8 rad/s (docs/reference.md's worst case): 21 rad of wheel rotation per 50 ms step
    if source == "static":
        cfg = WheelDisturbanceConfig(static_imbalance_enabled=True)
        wr, wa = _forced_pair(cfg, (0.0, 0.0, 418.8), positions=((0, 0, 0), (0, 0, 0), (0.1, 0, 0)))
        amp, axis = 0.1 * 2.08e-7 * 418.8 / 0.3, 2           # Dw Us Omega / Izz, rad/s
    elif source == "dynamic":
        cfg = WheelDisturbanceConfig(dynamic_imbalance_enabled=True)
        wr, wa = _forced_pair(cfg, (418.8, 0.0, 0.0), positions=((0, 0, 0),) * 3)
        amp, axis = 2.08e-9 * 418.8 / 0.3, 2                  # Ud Omega / Izz on Z
    else:
        cfg = WheelDisturbanceConfig(torque_ripple_enabled=True)
        wr, wa = _forced_pair(cfg, (0.0, 0.0, 400.0))          # 418.8 would alias 6 Omega to near 0 at 20 Hz
        amp, axis = 0.25 * 5e-3 / (0.3 * 6 * 400.0), 2         # k Nmax / (Izz p Omega)
    # the sampled oscillation has the analytic amplitude, and the step mean reproduces it sample by sample
    osc = wr[:, axis] - wr[:, axis].mean()
    assert 0.3 * amp < np.abs(osc).max() < 2.1 * amp
    assert np.abs(wa - wr).max() < 0.02 * amp


def test_ripple_can_scale_with_the_motor_torque():
    cfg = WheelDisturbanceConfig(torque_ripple_enabled=True, ripple_scales_with_torque=True)
    assert cfg.ripple_amplitude_nm(-2e-3) == pytest.approx(0.25 * 2e-3)
    assert WheelDisturbanceConfig(torque_ripple_enabled=True).ripple_amplitude_nm(0.0) == pytest.approx(0.25 * 5e-3)
    idle = Gyrostat(GyrostatParameters(wheel_disturbances=cfg, resolve_wheel_forcing=False),
                    wheel_speed_rad_s=(0.0, 0.0, 0.3), wheel_angle_rad=(0.0, 0.0, 0.2))
    for _ in range(20):
        idle.step()
    assert idle.wheel_speed_rad_s[2] == pytest.approx(0.3, abs=1e-9)    # an idle wheel does not cog


def test_wheel_angle_inside_a_step_is_continuous_hermite():
    g = Gyrostat(wheel_speed_rad_s=(10.0, -20.0, 300.0))
    assert g.wheel_angle_at(2, 0.0) == g.wheel_angle_rad[2]               # before any step
    th0 = list(g.wheel_angle_rad)
    g.step((1e-3, 0.0, -2e-3))
    h = g.params.step_s
    assert [g.wheel_angle_at(i, 0.0) for i in range(3)] == pytest.approx(th0, abs=1e-12)
    assert [g.wheel_angle_at(i, h) for i in range(3)] == pytest.approx(g.wheel_angle_rad, abs=1e-12)
    # constant acceleration inside: theta0 + Omega0 t + a t^2 / 2, relative to the reacting body:
    # a = tau (1/Iw + 1/(Izz - Iw))
    t = 0.02
    iw = g.params.wheel_inertia_kgm2[2]
    a = -2e-3 * (1.0 / iw + 1.0 / (0.30 - iw))
    assert g.wheel_angle_at(2, t) == pytest.approx((th0[2] + 300.0 * t + 0.5 * a * t * t) % (2 * math.pi), abs=1e-9)


def test_body_held_moves_only_the_rotors():
    g = Gyrostat(GyrostatParameters(body_held=True), wheel_speed_rad_s=(0.0, 5.0, 0.0))
    iw = g.params.wheel_inertia_kgm2[0]
    for _ in range(100):
        g.step((1e-3, 0.0, 0.0), (1.0, 1.0, 1.0), dt_s=0.005)
    assert g.w_bi_sbc == [0.0, 0.0, 0.0] and g.q_bi == [0.0, 0.0, 0.0, 1.0]
    assert g.wheel_speed_rad_s[0] == pytest.approx(1e-3 * 0.5 / iw, rel=1e-12)
    assert g.wheel_angle_rad[1] == pytest.approx(2.5, rel=1e-12)
