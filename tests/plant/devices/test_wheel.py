"""Wheel emulator: the open-loop numbers of docs/reference.md (tau 8 s, 451 rad/s, D = 0.4 -> ~1720 rpm).

The motor gives torque; the rotor is integrated by a body-held gyrostat (``BenchWheel``), its owner.
"""
import math

import pytest

from bus.catalogue import default_catalogue
from plant.devices.wheel import BenchWheel, WheelMotor, WheelNode, WheelParams, WheelStandNode, encoder_counts

RPM = 60 / (2 * math.pi)


def spin(duty, seconds, params=WheelParams(), dt=0.005):
    m = BenchWheel(params)
    m.duty = duty
    out = []
    for _ in range(int(seconds / dt)):
        m.step(dt)
        out.append(m.speed_rad_s)
    return m, out


@pytest.mark.parametrize("duty", [0.2, 0.25, 0.3, 0.4])
def test_time_constant_within_5_percent_of_8_s(duty):
    _, w = spin(duty, 80.0)
    final = w[-1]
    t63 = next(i for i, x in enumerate(w) if x >= 0.632 * final) * 0.005 + 0.005
    assert t63 == pytest.approx(8.0, rel=0.05)


def test_full_duty_and_d04_speeds():
    assert spin(1.0, 100.0)[1][-1] == pytest.approx(451.0, rel=1e-3)
    assert spin(0.4, 100.0)[1][-1] * RPM == pytest.approx(1720, abs=10)


def test_stall_torque_is_5_mnm():
    assert WheelParams().stall_torque_nm == pytest.approx(5e-3, rel=0.01)


def test_step_is_exact_for_any_dt():
    a, _ = spin(0.3, 10.0, dt=0.005)
    b, _ = spin(0.3, 10.0, dt=0.1)
    assert a.speed_rad_s == pytest.approx(b.speed_rad_s, rel=1e-9)


def test_viscous_friction_lowers_speed_and_time_constant():
    p = WheelParams(viscous_friction_nm_s=1e-5)
    m, w = spin(0.4, 100.0, p)
    damping = p.stall_torque_nm / p.no_load_speed_rad_s + 1e-5
    assert w[-1] == pytest.approx(p.stall_torque_nm * 0.4 / damping, rel=1e-4)


def test_coulomb_friction_holds_a_weakly_driven_rotor():
    p = WheelParams(coulomb_friction_nm=1e-3)
    m, w = spin(0.1, 5.0, p)            # 0.5 mNm drive < 1 mNm friction
    assert max(w) == 0.0
    m, w = spin(0.5, 60.0, p)
    assert w[-1] == pytest.approx((p.stall_torque_nm * 0.5 - 1e-3) / (p.stall_torque_nm / 451.0), rel=1e-3)


def test_coasting_rotor_with_coulomb_friction_stops_not_reverses():
    p = WheelParams(coulomb_friction_nm=1e-3, initial_speed_rad_s=5.0)
    m = BenchWheel(p)
    for _ in range(2000):
        m.step(0.005)
        assert m.speed_rad_s >= 0.0
    assert m.speed_rad_s == 0.0


def test_encoder_is_12_bit_angle():
    assert encoder_counts(math.pi) == 2048
    assert encoder_counts(2 * math.pi - 1e-9) == 4095


def test_motor_torque_is_the_step_mean_of_the_exact_solution():
    p = WheelParams()
    m = WheelMotor(p)
    m.duty = 0.4
    tau_e = p.rotor_inertia_kg_m2 / (p.stall_torque_nm / p.no_load_speed_rad_s)
    w_ss = 0.4 * p.no_load_speed_rad_s
    w1 = w_ss + (100.0 - w_ss) * math.exp(-0.05 / tau_e)
    assert m.torque_nm(100.0, 0.05) == pytest.approx(p.rotor_inertia_kg_m2 * (w1 - 100.0) / 0.05, rel=1e-12)
    assert WheelMotor(p, seized=True).torque_nm(100.0, 0.05) == 0.0


def test_stand_node_owns_the_rotors_and_the_encoder_reads_them():
    cat = default_catalogue()
    p = WheelParams(rotor_inertia_kg_m2=2 * 88.1e-6, pwm_timeout_s=10.0)
    wheels = {a: WheelNode(cat, a, p) for a in "XYZ"}
    stand = WheelStandNode(wheels)
    assert stand.gyro.params.wheel_inertia_kgm2 == (2 * 88.1e-6,) * 3     # the scenario's inertia
    wheels["Z"].motor.duty = 1.0
    sent = []
    for tick in range(401):                          # 400 steps: 2 s at full duty
        stand.on_sync(tick, sent.append)
        for w in wheels.values():
            w.on_sync(tick, sent.append)
    tau_e = 8.0                                      # Iw w_nl / Ts: the time constant does not depend on Iw
    assert wheels["Z"].speed_rad_s == pytest.approx(451.0 * (1 - math.exp(-2.0 / tau_e)), rel=1e-9)
    assert wheels["X"].speed_rad_s == 0.0
    enc_z = [m for m in sent if m.arbitration_id == cat["RW_ENC_Z"].frame_id]
    theta = stand.gyro.wheel_angle_rad[2]
    assert wheels["Z"].angle_rad(2.0) == pytest.approx(theta, abs=1e-12)
    assert enc_z and int.from_bytes(enc_z[-1].data[:2], "little") & 0xFFF == encoder_counts(theta)


def test_drive_above_friction_reverses_a_rotor_through_zero():
    # the rotor speed the dynamics give after a stop is not exactly 0 (the body's reaction):
    # a drive above the friction must still take it through zero, a drive below must hold it
    p = WheelParams(coulomb_friction_nm=2e-3)
    m = WheelMotor(p)
    m.duty = -0.6                                     # -3 mN m drive against 2 mN m friction
    tau = m.torque_nm(1e-9, 0.05)
    w1 = 1e-9 + tau * 0.05 / p.rotor_inertia_kg_m2
    damping = p.stall_torque_nm / p.no_load_speed_rad_s
    w_ss = (-0.6 * p.stall_torque_nm + 2e-3) / damping
    assert w1 == pytest.approx(w_ss * -math.expm1(-0.05 * damping / p.rotor_inertia_kg_m2), rel=1e-6)
    m.duty = -0.3                                     # -1.5 mN m: friction holds
    assert m.torque_nm(1e-9, 0.05) == pytest.approx(-p.rotor_inertia_kg_m2 * 1e-9 / 0.05)
