"""The shared timing contract (bus/contract.py) is what the DBC says, and both sides follow it."""
import pytest

from bus import contract
from bus.catalogue import default_catalogue


def test_the_contract_is_read_from_the_dbc():
    db = default_catalogue().db
    assert contract.TICK_MS == db.get_message_by_name("SYNC").cycle_time == 5
    assert contract.TICKS_PER_S * contract.TICK_MS == 1000
    assert contract.WHEEL_COMMAND_TICKS * contract.TICK_MS == db.get_message_by_name("RW_CMD_X").cycle_time
    assert contract.MAGNETIC_PERIOD_TICKS * contract.TICK_MS == db.get_message_by_name("MTQ_CMD").cycle_time
    on = db.get_message_by_name("MTQ_CMD").get_signal_by_name("ON_X")
    assert contract.MAX_ON_COUNTS * contract.ON_TIME_LSB_MS == on.maximum == 800
    assert contract.COIL_FREE_START_TICKS * contract.TICK_MS == on.maximum
    duty = db.get_message_by_name("RW_PWM_X").get_signal_by_name("DUTY")
    assert contract.PWM_FULL_SCALE == round(duty.maximum / duty.scale) == 1023
    states = db.get_message_by_name("HB_MAG").get_signal_by_name("STATE").choices
    assert states[contract.HB_OPERATIONAL] == "operational" and states[contract.HB_BOOT] == "boot"


def test_both_sides_take_their_periods_from_the_contract():
    from flightsw.adcs import app
    from flightsw.drivers import magnetometer, torquer, wheel
    from flightsw.wheel import controller, speed_loop
    from plant.devices import torquer as plant_torquer, wheel as plant_wheel
    assert app.PERIOD_TICKS == torquer.PERIOD_TICKS == contract.MAGNETIC_PERIOD_TICKS
    assert magnetometer.COIL_FREE_START_TICKS == contract.COIL_FREE_START_TICKS
    assert wheel.COMMAND_TICKS == app.CONTROL_TICKS == contract.WHEEL_COMMAND_TICKS
    assert controller.SPEED_LOOP_TICKS == contract.WHEEL_LOOP_TICKS
    assert speed_loop.DUTY_MAX == plant_wheel.PWM_FULL_SCALE == contract.PWM_FULL_SCALE
    assert plant_torquer.TorquerParams().period_s == contract.MAGNETIC_PERIOD_S


@pytest.mark.parametrize("tick_s", [0.0025, 0.01, 1e-4, float("nan"), True])
def test_a_tick_the_firmware_cannot_follow_is_refused(tick_s):
    with pytest.raises(ValueError, match=r"expected 0.005 \(the DBC's SYNC tick\)"):
        contract.check_tick_s(tick_s)
    assert contract.check_tick_s(0.005) == 0.005
