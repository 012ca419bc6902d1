"""Spacecraft node: dynamics in the world, torquer torque, nominal start."""
import math

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from plant import disturbances as dist
from plant.quaternion import quat_to_dcm
from plant.wheel_disturbances import WheelDisturbanceConfig
from plant.devices.torquer import TorquerNode, TorquerParams
from plant.devices.wheel import WheelNode, WheelParams
from plant.spacecraft import SpacecraftNode, SpacecraftParams
from plant.truth import Truth
from plant.world.environment import World


@pytest.fixture(scope="module")
def world():
    w = World()
    w.precompute(200.0)
    return w


def build(world, wheel=WheelParams(), wheel_disturbances=None, **kw):
    cat = default_catalogue()
    wheels = {a: WheelNode(cat, a, wheel) for a in "XYZ"}
    torquer = TorquerNode(cat, TorquerParams())
    truth = Truth()
    sc = SpacecraftNode(SpacecraftParams(**kw), world, wheels, torquer, truth, wheel_disturbances)
    return sc, torquer, wheels, truth


QUIET = dict(gravity_gradient=False, aerodynamic=False, solar_pressure=False)


def run(sc, torquer, ticks, wheels=()):
    for tick in range(ticks):
        torquer.on_sync(tick, lambda m: None)
        sc.on_sync(tick, lambda m: None)


def test_nominal_start_has_no_rate_relative_to_orc(world):
    sc, torquer, _, truth = build(world, gravity_gradient=False, aerodynamic=False, solar_pressure=False)
    run(sc, torquer, 1)
    assert np.abs(sc.rate_orc_sbc()).max() < 1e-12
    assert abs(abs(sc.q_bo()[3]) - 1.0) < 1e-12
    run(sc, torquer, 2000)                         # 10 s later still aligned (orbit rate followed)
    assert np.abs(sc.rate_orc_sbc()).max() < 1e-6


def test_torque_free_momentum_is_conserved_through_the_node(world):
    sc, torquer, _, _ = build(world, gravity_gradient=False, aerodynamic=False, solar_pressure=False,
                              initial_rate_orc_deg_s=(2.0, -2.0, 2.0))
    h0 = np.array(sc.gyro.angular_momentum_inertial())
    run(sc, torquer, 20000)                        # 100 s
    h1 = np.array(sc.gyro.angular_momentum_inertial())
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-10


def test_coil_torque_is_m_cross_b(world):
    sc, torquer, _, truth = build(world, gravity_gradient=False, aerodynamic=False, solar_pressure=False)
    torquer._on_command((80, 0, 0, 0))            # +X coil at 2 A m^2 for 0.8 s
    h0 = np.array(sc.gyro.angular_momentum_inertial())
    run(sc, torquer, 200)
    dh = np.array(sc.gyro.angular_momentum_inertial()) - h0
    # expected: integral of A^T (m x B_sbc) dt over 0.8 s; the body barely moves, so use the mean
    b_sbc = truth.dcm_bi @ (np.asarray(world.snapshot(0.4).b_eci_nt) * 1e-9)
    expected = truth.dcm_bi.T @ np.cross([2.0, 0.0, 0.0], b_sbc) * 0.8
    assert dh == pytest.approx(expected, rel=2e-3, abs=1e-9)


def test_wheel_torque_spins_the_wheel_and_counters_the_body(world):
    sc, torquer, wheels, _ = build(world, gravity_gradient=False, aerodynamic=False, solar_pressure=False)
    wheels["Z"].motor.duty = 1.0
    h0 = np.array(sc.gyro.angular_momentum_inertial())
    run(sc, torquer, 2000)                          # 10 s of full duty
    wz = sc.gyro.wheel_speed_rad_s[2]
    assert wz == pytest.approx(451.0 * (1 - math.exp(-10 / 8.0)), rel=0.01)
    assert np.linalg.norm(np.array(sc.gyro.angular_momentum_inertial()) - h0) < 1e-9
    assert sc.gyro.w_bi_sbc[2] < 0                   # the body turns the other way


def test_step_must_fit_the_tick(world):
    with pytest.raises(ValueError, match="whole number"):
        build(world, step_s=0.0123)


# ------------------------------------------------------------------ one owner of the rotor state

@pytest.mark.parametrize("iw", [88.1e-6, 2.5e-4])
def test_rotor_inertia_from_the_wheel_parameters_reaches_the_dynamics(world, iw):
    sc, torquer, wheels, _ = build(world, wheel=WheelParams(rotor_inertia_kg_m2=iw), **QUIET)
    assert sc.gyro.params.wheel_inertia_kgm2 == (iw, iw, iw)
    wheels["Z"].motor.duty = 1.0
    h0 = np.array(sc.gyro.angular_momentum_inertial())
    w0_z = sc.gyro.w_bi_sbc[2]
    run(sc, torquer, 2000)                          # 10 s of full duty
    # the stall torque Iw w_nl / tau scales with Iw, so the rotor follows the same 8 s curve only if
    # the dynamics integrate it with the same Iw; momentum is then conserved and the body takes Iw Omega
    assert sc.gyro.wheel_speed_rad_s[2] == pytest.approx(451.0 * (1 - math.exp(-10 / 8.0)), rel=1e-3)
    assert np.linalg.norm(np.array(sc.gyro.angular_momentum_inertial()) - h0) < 1e-9
    # the body took the rotor's momentum: dw_z is about -Iw dOmega / Izz (within the body's slow drift)
    dw = sc.gyro.w_bi_sbc[2] - w0_z
    assert dw == pytest.approx(-iw * sc.gyro.wheel_speed_rad_s[2] / 0.30, rel=0.02)


def test_encoder_reads_the_rotor_angle_from_the_dynamics(world):
    sc, torquer, wheels, _ = build(world, initial_wheel_speed_rpm=(0.0, 1000.0, -3000.0), **QUIET)
    g = sc.gyro
    for tick in range(25):
        torquer.on_sync(tick, lambda m: None)
        sc.on_sync(tick, lambda m: None)
        t = tick * TICK_S
        if tick % sc.step_ticks == 0:               # a step boundary: the step just taken starts here
            assert wheels["Y"].angle_rad(t) == pytest.approx(g.segment.th0[1], abs=1e-12)
        assert wheels["Z"].angle_rad(t) == g.wheel_angle_at(2, t)
        assert wheels["Y"].speed_rad_s is not None and wheels["Y"].speed_rad_s == g.wheel_speed_rad_s[1]
    # from 1000 rpm at duty 0 the back-EMF slows it with tau = 8 s: theta = Omega0 tau (1 - e^(-t/tau)),
    # relative to a body that reacts (Iw/Iyy = 2e-4 of the 0.09 rad slow-down: 2e-5 rad)
    om0 = 1000 * 2 * math.pi / 60
    assert wheels["Y"].angle_rad(0.12) == pytest.approx((om0 * 8.0 * -math.expm1(-0.12 / 8.0)) % (2 * math.pi), abs=5e-5)


# ------------------------------------------------------------------ each disturbance, on its own

def _torque_now(sc, tick=0):
    ws = sc.world.snapshot(tick * TICK_S)
    return np.array(sc._external_torque(tick, ws, quat_to_dcm(sc.gyro.q_bi))), ws


def test_residual_dipole_torque_is_m_cross_b(world):
    m = (0.02, -0.015, 0.01)
    sc, _, _, _ = build(world, residual_dipole_am2=m, **QUIET)
    tau, ws = _torque_now(sc)
    b_sbc = np.array(quat_to_dcm(sc.gyro.q_bi)) @ (np.asarray(ws.b_eci_nt) * 1e-9)
    assert tau == pytest.approx(np.cross(m, b_sbc), rel=1e-12, abs=1e-24)
    assert 1e-7 < np.linalg.norm(tau) < 0.027 * 6e-5            # |m| |B|, |B| < 60 uT at 500 km


def test_gravity_gradient_torque_is_3_mu_over_r3(world):
    sc, _, _, _ = build(world, gravity_gradient=True, aerodynamic=False, solar_pressure=False)
    # tilt the body 45 deg about X from ORC: nadir half-way between body Y and Z
    from plant.quaternion import quat_from_axis_angle, quat_multiply
    q = quat_multiply(quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(45.0)), sc.gyro.q_bi)
    sc.gyro.q_bi = list(q)
    tau, ws = _torque_now(sc)
    r = float(np.linalg.norm(ws.r_eci_m))
    peak = 3 * dist.MU_EARTH_M3_S2 / r ** 3 * (0.45 - 0.30) / 2      # about X, 2.8e-7 N m (docs/reference.md)
    assert abs(tau[0]) == pytest.approx(peak, rel=1e-3)
    assert abs(tau[1]) < 1e-3 * peak and abs(tau[2]) < 1e-3 * peak
    assert peak == pytest.approx(2.8e-7, rel=0.02)
    # the torque turns the minimum-inertia axis (Z) towards nadir, so about X it undoes the tilt
    assert tau[0] < 0
    assert sc.active_disturbances()["gravity_gradient"]["peak_torque_nm"] == pytest.approx(
        3 * dist.MU_EARTH_M3_S2 / r ** 3 * (0.45 - 0.30) / 2, rel=1e-3)


def test_aerodynamic_torque_order_and_direction(world):
    sc, _, _, _ = build(world, gravity_gradient=False, aerodynamic=True, solar_pressure=False)
    tau, ws = _torque_now(sc)
    # body = ORC: the flow hits +X; drag -X acting 1 cm above the centre of mass (+Z offset): torque -Y
    q = 0.5 * ws.density_kg_m3 * 2.2 * (7.6e3 - 0.5e3) ** 2 * 0.12 * 0.01
    assert tau[1] < 0 and abs(tau[1]) == pytest.approx(q, rel=0.3)
    assert abs(tau[0]) < 0.05 * abs(tau[1]) and abs(tau[2]) < 0.05 * abs(tau[1])


def test_solar_pressure_torque_order_and_direction(world):
    sc, _, _, _ = build(world, gravity_gradient=False, aerodynamic=False, solar_pressure=True)
    tau, ws = _torque_now(sc)
    assert ws.sunlit_fraction == 1.0
    s_sbc = np.array(quat_to_dcm(sc.gyro.q_bi)) @ np.asarray(ws.sun_eci)
    # a box with its centre of pressure 1 cm along +Z: tau = l x F, F about -P A s: normal to Z
    assert abs(tau[2]) < 1e-3 * np.linalg.norm(tau)
    assert 4.56e-6 * 0.09 * 0.01 * 0.3 < np.linalg.norm(tau) < 4.56e-6 * 0.42 * 2 * 0.01
    assert np.dot(tau, np.cross((0.0, 0.0, 1.0), -s_sbc)) > 0


def test_wheel_imbalance_in_the_mission_dynamics(world):
    """A wheel at 4000 rpm with static imbalance: the body rate jitters at the thesis' amplitude."""
    def rates(cfg):
        sc, torquer, _, _ = build(world, wheel_disturbances=cfg, initial_wheel_speed_rpm=(0.0, 0.0, 4000.0), **QUIET)
        out = []
        for tick in range(400):
            torquer.on_sync(tick, lambda m: None)
            sc.on_sync(tick, lambda m: None)
            if tick % sc.step_ticks == 0:
                out.append(sc.gyro.w_bi_sbc[2])
        return np.array(out)
    # against the same run without it (the coasting wheel's back-EMF torque turns the body too)
    osc = rates(WheelDisturbanceConfig(static_imbalance_enabled=True)) - rates(None)
    om = 4000 * 2 * math.pi / 60
    amp = 0.1 * 2.08e-7 * om / 0.30                  # Dw Us Omega / Izz: 5.99 arcsec/s (docs/reference.md)
    assert 0.3 * amp < np.abs(osc - osc.mean()).max() < 2.1 * amp


# ------------------------------------------------------------------ the active list

def test_active_disturbances_match_the_scenario(world):
    from tools import scenario
    scn = scenario.load("mission")
    cat = default_catalogue()
    wheels = {a: WheelNode(cat, a, scn.params("wheel")) for a in "XYZ"}
    sc = SpacecraftNode(scn.params("spacecraft"), world, wheels, None, Truth(), scn.params("wheel_disturbances"))
    active = sc.active_disturbances()
    assert set(active) == {"gravity_gradient", "aerodynamic_drag", "solar_radiation_pressure", "residual_dipole",
                           "wheel_static_imbalance", "wheel_dynamic_imbalance", "wheel_torque_ripple",
                           "encoder_quantisation", "pwm_quantisation"}
    assert active["residual_dipole"]["dipole_am2"] == list(scn.params("spacecraft").residual_dipole_am2)
    assert 0.01 <= active["residual_dipole"]["magnitude_am2"] <= 0.05
    assert active["wheel_static_imbalance"]["us_kg_m"] == 2.08e-7
    assert active["wheel_static_imbalance"]["forcing"] == "step_mean"
    assert active["wheel_torque_ripple"]["poles"] == 6
    off, _, _, _ = build(world, gravity_gradient=False, aerodynamic=True, solar_pressure=False)
    assert set(off.active_disturbances()) == {"aerodynamic_drag", "encoder_quantisation", "pwm_quantisation"}


# ----------------------------------------------------------------------------- products of inertia

PRODUCTS = (0.012, -0.009, 0.015)        # [Ixy, Ixz, Iyz], kg m^2: 3-5 % of the moments


def test_inertia_tensor_sign_convention_and_principal_moments():
    p = SpacecraftParams(inertia_kg_m2=(0.40, 0.45, 0.30), inertia_products_kg_m2=(0.01, 0.02, 0.03))
    j = np.array(p.inertia_tensor())
    assert np.array_equal(j, [[0.40, -0.01, -0.02], [-0.01, 0.45, -0.03], [-0.02, -0.03, 0.30]])
    # a point mass m at (x, y, z): J = m (|r|^2 I - r r^T), so Ixy = m x y enters as -m x y
    m, r = 2.0, np.array([0.1, 0.2, -0.3])
    point = SpacecraftParams(inertia_kg_m2=tuple(m * (r @ r - r * r) + 1.0),
                             inertia_products_kg_m2=(m * r[0] * r[1], m * r[0] * r[2], m * r[1] * r[2]))
    assert np.allclose(point.inertia_tensor(), m * (r @ r * np.eye(3) - np.outer(r, r)) + np.eye(3), atol=1e-15)
    assert np.allclose(sorted(p.principal_moments_kg_m2()), np.linalg.eigvalsh(j))
    assert np.array_equal(SpacecraftParams().inertia_tensor(), np.diag([0.40, 0.45, 0.30]))
    assert not np.signbit(SpacecraftParams().inertia_tensor()).any()      # no -0.0 in the default


@pytest.mark.parametrize("kw, needle", [
    (dict(inertia_products_kg_m2=(0.5, 0.0, 0.0)), "positive definite"),
    (dict(inertia_products_kg_m2=(0.2, 0.0, 0.0)), "triangle inequality"),     # principal 0.627 > 0.223 + 0.3
    (dict(inertia_kg_m2=(0.1, 0.1, 0.3)), "triangle inequality"),
    (dict(inertia_products_kg_m2=(0.0, float("nan"), 0.0)), "expected finite numbers"),
])
def test_bad_mass_properties_are_refused_naming_them(kw, needle):
    with pytest.raises(ValueError, match=needle) as info:
        SpacecraftParams(**kw)
    assert "spacecraft.inertia" in str(info.value)


def test_the_products_reach_the_dynamics_and_the_gravity_gradient(world):
    sc, *_ = build(world, inertia_products_kg_m2=PRODUCTS)
    tensor = SpacecraftParams(inertia_products_kg_m2=PRODUCTS).inertia_tensor()
    assert sc.gyro.params.inertia_sbc_kgm2 == tensor
    assert sc.inertia == tensor
    gg = sc.active_disturbances()["gravity_gradient"]
    assert gg["inertia_products_kg_m2"] == list(PRODUCTS)
    pm = SpacecraftParams(inertia_products_kg_m2=PRODUCTS).principal_moments_kg_m2()
    r = np.linalg.norm(world.snapshot(0.0).r_eci_m)
    assert gg["peak_torque_nm"] == pytest.approx(1.5 * dist.MU_EARTH_M3_S2 / r ** 3 * (max(pm) - min(pm)))


def test_torque_free_body_with_products_conserves_momentum_and_energy(world):
    sc, torquer, _, _ = build(world, inertia_products_kg_m2=PRODUCTS, initial_rate_orc_deg_s=(2.0, -2.0, 2.0),
                              initial_wheel_speed_rpm=(1000.0, -2000.0, 3000.0), **QUIET)
    for wheel in sc.wheels:
        wheel.motor.torque_nm = lambda speed, dt: 0.0            # rotors coast: no internal torque either
    h0, e0 = np.array(sc.gyro.angular_momentum_inertial()), sc.gyro.kinetic_energy_j()
    w0 = np.array(sc.gyro.w_bi_sbc)
    run(sc, torquer, 40000)                                      # 200 s, 4000 steps of 50 ms
    h1, e1 = np.array(sc.gyro.angular_momentum_inertial()), sc.gyro.kinetic_energy_j()
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-10
    assert abs(e1 - e0) / e0 < 1e-10
    assert np.degrees(np.arccos(np.dot(w0, sc.gyro.w_bi_sbc) / np.linalg.norm(w0)
                                / np.linalg.norm(sc.gyro.w_bi_sbc))) > 1.0   # and the body did move


SPIN_DEG_S = np.array([0.0, 6.0, 0.0])    # about body Y, the major axis (0.45 kg m^2): a stable spin


def _spin(world, products, seconds=300.0):
    """Body rates (deg/s, one row per 50 ms step) of a torque-free body started spinning about body Y,
    its rotors coasting (no motor torque: their absolute axial momenta stay constant)."""
    sc, torquer, _, _ = build(world, inertia_products_kg_m2=products, initial_attitude="quaternion", **QUIET)
    for wheel in sc.wheels:
        wheel.motor.torque_nm = lambda speed, dt: 0.0
    sc.gyro.w_bi_sbc = list(np.radians(SPIN_DEG_S))
    rates = []
    for tick in range(int(round(seconds / TICK_S))):
        torquer.on_sync(tick, lambda m: None)
        if tick % sc.step_ticks == 0:
            rates.append(np.degrees(sc.gyro.w_bi_sbc))
        sc.on_sync(tick, lambda m: None)
    return np.array(rates), sc


def test_a_spin_about_a_non_principal_axis_nutates_as_eulers_equation_with_the_full_tensor_says(world):
    from scipy.integrate import solve_ivp
    quiet, _ = _spin(world, (0.0, 0.0, 0.0))                    # Y principal: the spin stays put
    assert np.abs(quiet[:, [0, 2]]).max() < 1e-12
    rates, sc = _spin(world, (0.0, 0.0, 0.02))                  # Iyz: Y is 7.5 deg off the major axis
    off_axis = np.degrees(np.arctan2(np.hypot(rates[:, 0], rates[:, 2]), rates[:, 1]))
    peak = int(np.argmax(off_axis))
    assert 10.0 < off_axis[peak] < 20.0                          # the rate cones about the major axis ...
    assert off_axis[peak:].min() < 1.0                           # ... and comes back: a nutation
    # ... as the general Euler equation J_eff dw/dt = -w x (J_eff w + A h), h constant, says
    jeff = np.array(sc.gyro.params.effective_inertia_sbc_kgm2())
    h = np.array(sc.gyro.params.wheel_inertia_kgm2) * np.radians(SPIN_DEG_S)   # rotors at rest relative
    jinv = np.linalg.inv(jeff)
    t = 0.05 * np.arange(len(rates))
    ref = solve_ivp(lambda _t, w: -jinv @ np.cross(w, jeff @ w + h), (0.0, t[-1]), np.radians(SPIN_DEG_S),
                    method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t)
    assert np.abs(np.degrees(ref.y.T) - rates).max() < 1e-7
