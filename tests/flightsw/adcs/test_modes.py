import math

import pytest

from flightsw.adcs.modes import COARSE, FINE, IMAGING, NOMINAL, SAFE, TARGET, ModeInputs, ModeManager, Window
from tools.scenario import WINDOW_SCHEMA

DEG = math.pi / 180


def manager(**kw):
    return ModeManager(detumble_rate_rad_s=0.5 * DEG, detumble_hold_s=60.0, fine_entry_deg=5.0,
                       fine_exit_deg=10.0, **kw)


def inputs(t, rate_deg=0.1, converged=True, fss=True, err=1.0, safe=None):
    return ModeInputs(t, rate_deg * DEG, converged, fss, err, safe)


def test_safe_to_nominal_needs_slow_rate_held_and_a_converged_estimator():
    m = manager()
    assert m.update(inputs(0, rate_deg=2.0)) == SAFE
    assert m.update(inputs(10)) == SAFE                    # slow from t=10 ...
    assert m.update(inputs(69)) == SAFE                    # ... held 59 s only
    assert m.update(inputs(70, converged=False)) == SAFE   # held, but estimator not converged
    assert m.update(inputs(71)) == NOMINAL
    assert m.history[-1] == (71, NOMINAL, "detumbled")


def test_a_fast_sample_restarts_the_hold():
    m = manager()
    m.update(inputs(0))
    m.update(inputs(50, rate_deg=0.6))
    assert m.update(inputs(100)) == SAFE
    assert m.update(inputs(160)) == NOMINAL


def test_coarse_then_fine_sun_tracking_with_hysteresis():
    m = manager(mode=NOMINAL)
    m.update(inputs(0, err=7.0))
    assert m.submode == COARSE
    m.update(inputs(1, err=4.0))
    assert m.submode == FINE
    m.update(inputs(2, err=8.0))
    assert m.submode == FINE                               # between entry and exit
    m.update(inputs(3, fss=False))
    assert m.submode == COARSE                             # eclipse


def window(mode: str, start_s: float, end_s: float) -> Window:
    """A window with the scenario's defaults for everything but its mode and times."""
    defaults = {key: spec[3] for key, spec in WINDOW_SCHEMA.items() if key not in ("mode", "start_s", "end_s")}
    return Window(mode, start_s, end_s, **defaults)


def test_scheduled_windows_and_return_to_nominal():
    m = manager(mode=NOMINAL, windows=[window(IMAGING, 100, 200), window(TARGET, 300, 400)])
    assert m.update(inputs(99)) == NOMINAL
    assert m.update(inputs(100)) == IMAGING
    assert m.update(inputs(200)) == NOMINAL
    assert m.update(inputs(350)) == TARGET
    assert m.update(inputs(400)) == NOMINAL


def test_fault_forces_safe_from_any_mode_and_windows_do_not_leave_safe():
    m = manager(mode=NOMINAL, windows=[window(IMAGING, 0, 1000)])
    assert m.update(inputs(1)) == IMAGING
    assert m.update(inputs(2, safe="node RWC_X silent")) == SAFE
    assert m.history[-1][2] == "node RWC_X silent"
    assert m.update(inputs(3)) == SAFE                     # schedule never pulls out of SAFE


def test_only_safe_and_nominal_can_be_commanded():
    m = manager()
    m.request(5, NOMINAL, "ground")
    assert m.mode == NOMINAL
    with pytest.raises(ValueError, match="cannot be commanded"):
        m.request(6, IMAGING, "ground")


def test_a_commanded_safe_is_not_left_on_the_next_cycle():
    m = manager(mode=NOMINAL)
    m.update(inputs(0))
    m.request(10, SAFE, "ground")
    assert m.update(inputs(11)) == SAFE                    # the detumble hold starts again
    assert m.update(inputs(80)) == NOMINAL


def test_parameters_set_in_flight_reach_the_mode_logic():
    from bus.catalogue import default_catalogue
    from tools import scenario
    from tools.composition.flight_system import build_flight
    _, app = build_flight(default_catalogue(), scenario.load("mission"))
    app.set_param("DETUMBLE_HOLD_S", 7.0)
    app.set_param("WHEEL_SAT_RPM", 2000.0)
    app._apply_params()
    assert app.modes.detumble_hold_s == 7.0 and app.fdir.limits.wheel_saturation_rpm == 2000.0
