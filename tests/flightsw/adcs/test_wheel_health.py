"""The friction estimate against the plant's wheel motor (plant/devices/wheel.py) driven by duty."""
import math

import pytest

from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from flightsw.adcs.wheel_health import STALL_TORQUE_NM, WheelFrictionEstimator
from plant.devices.wheel import BenchWheel, WheelParams

SPEED_LSB_RPM = default_catalogue()["RW_TLM_X"].signal("SPEED").scale


def estimate(params: WheelParams, duties, seized=False, period_ticks=200, filter_s=10.0):
    """Run the motor through ``duties`` (one per telemetry period) and feed the estimator 1 Hz samples
    quantised as RW_TLM (its SPEED LSB from the DBC, duty / 1023)."""
    motor = BenchWheel(params, seized=seized)
    est = WheelFrictionEstimator(filter_s)
    tick = 0
    for duty in duties:
        motor.duty = round(duty * 1023) / 1023
        for _ in range(period_ticks):
            motor.step(TICK_S)
            tick += 1
        rpm = round(motor.speed_rad_s * 60 / (2 * math.pi) / SPEED_LSB_RPM) * SPEED_LSB_RPM
        est.update(tick, rpm, motor.duty)
    return est.friction_nm


DUTIES = [0.3] * 20 + [0.8] * 20 + [-0.5] * 40 + [0.1] * 40


def test_a_healthy_wheel_reads_near_zero_through_speed_changes():
    assert abs(estimate(WheelParams(), DUTIES)) < 0.05e-3


@pytest.mark.parametrize("coulomb", [0.5e-3, 2e-3])
def test_raised_coulomb_friction_is_measured(coulomb):
    got = estimate(WheelParams(coulomb_friction_nm=coulomb), [0.6] * 120)
    assert got == pytest.approx(coulomb, rel=0.05)


def test_a_seized_wheel_reads_the_stall_torque():
    assert estimate(WheelParams(), [1.0] * 120, seized=True) == pytest.approx(STALL_TORQUE_NM, rel=0.01)


def test_a_repeated_sample_changes_nothing_and_a_bad_filter_is_refused():
    est = WheelFrictionEstimator()
    est.update(200, 100.0, 0.5)
    est.update(400, 100.0, 0.5)
    before = est.friction_nm
    assert est.update(400, 0.0, -1.0) == before
    with pytest.raises(ValueError, match="filter_s"):
        WheelFrictionEstimator(0.0)
