"""The wheel command owner: a control output flown (torque clipped, or speed), SAFE's hold and WHEEL_TEST."""
import numpy as np
import pytest

from flightsw.adcs.control.attitude_control import AttitudeCommand
from flightsw.adcs.control.reference import Reference
from flightsw.adcs.stages.records import ControlOutput
from flightsw.adcs.stages.wheel_command import WHEEL_TORQUE_MAX_NM, WheelCommandOwner


def output(torque, speed=(1.0, 2.0, 3.0)):
    cmd = AttitudeCommand(np.zeros(3), np.asarray(torque), np.asarray(speed), 0.1, False, False, 1.0, (False,) * 3)
    return ControlOutput(Reference(np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), "sun"), cmd)


def test_torque_mode_clips_each_wheel_to_the_torque_limit(recorder, rec):
    owner = WheelCommandOwner(recorder)
    out = output([2 * WHEEL_TORQUE_MAX_NM, -1e-3, -3 * WHEEL_TORQUE_MAX_NM])
    owner.fly(out, torque_mode=True)
    assert recorder.sets == [("X", "torque", WHEEL_TORQUE_MAX_NM), ("Y", "torque", -1e-3),
                             ("Z", "torque", -WHEEL_TORQUE_MAX_NM)]
    assert owner.flown is out


def test_speed_mode_sends_the_speed_commands(recorder, rec):
    WheelCommandOwner(recorder).fly(output([0.0, 0.0, 0.0], speed=[10.0, -20.0, 30.0]), torque_mode=False)
    assert recorder.sets == [("X", "speed", 10.0), ("Y", "speed", -20.0), ("Z", "speed", 30.0)]


def test_safe_holds_the_speeds_it_began_with_and_a_wheel_test_overrides_one(recorder, rec):
    owner = WheelCommandOwner(recorder)
    owner.flown = output([0.0] * 3)
    assert owner.cycle(rec.inputs(rpm=(100.0, 200.0, 300.0)), rec.decision("SAFE", entered_safe=True))
    assert recorder.sets == [("X", "speed", 100.0), ("Y", "speed", 200.0), ("Z", "speed", 300.0)]
    assert owner.flown is None
    owner.request_test("Y", -500.0)
    recorder.sets.clear()
    owner.cycle(rec.inputs(rpm=(150.0, 250.0, 350.0)), rec.decision("SAFE"))     # SAFE keeps its first speeds
    assert recorder.sets == [("X", "speed", 100.0), ("Y", "speed", -500.0), ("Z", "speed", 300.0)]


def test_a_wheel_test_ends_with_safe(recorder, rec):
    owner = WheelCommandOwner(recorder)
    owner.cycle(rec.inputs(), rec.decision("SAFE", entered_safe=True))
    owner.request_test("X", 900.0)
    assert not owner.cycle(rec.inputs(), rec.decision("NOMINAL"))     # flown by the control: nothing held
    owner.cycle(rec.inputs(rpm=(1.0, 2.0, 3.0)), rec.decision("SAFE", entered_safe=True))
    assert recorder.sets[-3:] == [("X", "speed", 1.0), ("Y", "speed", 2.0), ("Z", "speed", 3.0)]


def test_a_pointing_mode_without_estimate_holds_the_speeds_of_now(recorder, rec):
    owner = WheelCommandOwner(recorder)
    assert owner.cycle(rec.inputs(rpm=(5.0, 6.0, 7.0)), rec.decision("NOMINAL", estimate=False))
    assert recorder.sets == [("X", "speed", 5.0), ("Y", "speed", 6.0), ("Z", "speed", 7.0)]


@pytest.mark.parametrize("reporting", [False])
def test_nothing_is_held_before_the_wheels_report(recorder, rec, reporting):
    assert WheelCommandOwner(recorder).cycle(rec.inputs(reporting=reporting), rec.decision("SAFE"))
    assert recorder.sets == []
