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


def test_the_wheel_limits_are_read_from_the_dbc():
    db = default_catalogue().db
    angle = db.get_message_by_name("RW_ENC_Z").get_signal_by_name("ANGLE")
    assert contract.ENCODER_COUNTS == 2 ** angle.length == round(360 / angle.scale) == 4096
    sp = db.get_message_by_name("RW_CMD_Y").get_signal_by_name("SETPOINT")
    assert contract.WHEEL_SPEED_LIMIT_HALF_RPM == sp.maximum == -sp.minimum == 12000
    assert contract.WHEEL_SPEED_LIMIT_RPM == 6000 == contract.WHEEL_SPEED_LIMIT_HALF_RPM // 2
    # the aliasing limit: half a turn per tick
    assert contract.WHEEL_SPEED_LIMIT_RPM == 60 * (contract.ENCODER_COUNTS // 2) / contract.ENCODER_COUNTS \
        / contract.TICK_S
    assert contract.WHEEL_TORQUE_LIMIT_UNM == 5000
    assert "torque 1 uNm (|sp| <= 5000)" in db.get_message_by_name("RW_CMD_X").comment


def test_every_side_takes_the_wheel_limits_from_the_contract():
    from flightsw.wheel import controller, encoder
    from plant.devices import wheel as plant_wheel
    from tools import scenario
    assert controller.SETPOINT_LIMIT[controller.MODE_SPEED] == contract.WHEEL_SPEED_LIMIT_HALF_RPM
    assert controller.SETPOINT_LIMIT[controller.MODE_TORQUE] == contract.WHEEL_TORQUE_LIMIT_UNM
    assert 2 ** encoder.ENCODER_BITS == plant_wheel.ENCODER_COUNTS == contract.ENCODER_COUNTS
    assert scenario.MODE_LIMITS["speed"] == contract.WHEEL_SPEED_LIMIT_RPM
    assert scenario.MODE_LIMITS["torque"] == contract.WHEEL_TORQUE_LIMIT_UNM * 1e-6


@pytest.mark.parametrize("old, new, match", [
    ("torque 1 uNm (|sp| <= 5000)", "torque up to 5000 uNm", "must state each mode's SETPOINT limit"),
    ("speed 0.5 rpm (|sp| <= 12000)", "speed 0.25 rpm (|sp| <= 12000)", "aliasing limit, 6000 rpm"),
    ("(1,0) [-12000|12000] \"\" RWC_Z", "(1,0) [-12000|11000] \"\" RWC_Z", "symmetric range"),
    ("duty counts of 1/1023 (|sp| <= 1023)", "duty counts of 1/1000 (|sp| <= 1000)", "RW_PWM_\\* DUTY"),
])
def test_a_dbc_that_breaks_a_wheel_limit_is_refused(old, new, match, tmp_path, monkeypatch):
    """The rules hold for the DBC actually read: a broken copy of it makes the contract refuse to load."""
    import importlib

    import bus.catalogue as cat
    text = cat.DBC_PATH.read_text()
    assert old in text
    broken = tmp_path / "adcs.dbc"
    broken.write_text(text.replace(old, new))
    monkeypatch.setattr(cat, "default_catalogue", lambda: cat.Catalogue(broken))
    try:
        with pytest.raises(ValueError, match=match):
            importlib.reload(contract)
    finally:
        monkeypatch.undo()
        importlib.reload(contract)
