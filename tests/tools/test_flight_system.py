"""The flight side built from a scenario: the OBC's TLE is the truth's, aged as [onboard_tle] says; the
tracker mounting is the scenario's unless the flight is told another (Scenario.flight_model)."""
import numpy as np
import pytest

from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2
from tools import scenario
from tools.composition.flight_system import build_flight, onboard_tle
from tools.composition.plant_system import make_world

TIMES_S = (0.0, 1500.0, 3000.0)


def _onboard_position_error_m(overrides):
    """|r_OBC - r_truth| (m) at TIMES_S of the mission scenario with these overrides, and the two epochs."""
    scn = scenario.load("mission", overrides)
    _nodes, app = build_flight(default_catalogue(), scn)
    world = make_world(scn)
    out = []
    for t in TIMES_S:
        st = app.orbit.state(int(round(t / TICK_S)))
        out.append(np.linalg.norm(st.r_eci_m - np.asarray(world.snapshot(t).r_eci_m)))
    return np.array(out), app.orbit.epoch_utc, world.orbit.start_utc


def test_by_default_the_obc_holds_the_truths_tle():
    assert onboard_tle(scenario.load("mission")) == (REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2)
    err, obc_epoch, start = _onboard_position_error_m(None)
    assert obc_epoch == start
    assert err.max() < 10.0                  # the two sides' frames only (0.12" nutation: 4 m)


def test_an_older_onboard_tle_gives_a_larger_onboard_position_error_against_the_truth():
    base, _, _ = _onboard_position_error_m(None)
    errs = {age: _onboard_position_error_m({"onboard_tle": {"age_days": age, "drag_error": 0.3}})[0]
            for age in (1.0, 3.0, 7.0)}
    assert base.max() < errs[1.0].min() < errs[3.0].min() < errs[7.0].min()
    assert errs[7.0].min() > 20e3             # 29 km along track after a week with 30 % drag error
    # the OBC's clock starts at the truth's start, not at the old TLE's epoch a week before
    err, obc_epoch, start = _onboard_position_error_m({"onboard_tle": {"age_days": 7.0, "drag_error": 0.0}})
    assert obc_epoch == start
    assert err.max() < 30.0                   # an old TLE that predicts the drag right knows the orbit


def test_a_bad_onboard_tle_age_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"\[onboard_tle\]\.age_days: 40.0 is out of range"):
        scenario.load("mission", {"onboard_tle": {"age_days": 40.0}})


def test_the_flight_is_built_with_the_tracker_mounting_it_was_told():
    from bus.star_tracker_frame import sensor_from_body
    scn = scenario.load("mission", {"star_tracker": {"boresight_sbc": [0.001, 0.7071, -0.7071]}})
    cat = default_catalogue()
    _, app = build_flight(cat, scn)                        # told nothing: the scenario's (true) mounting
    assert np.allclose(app.d["str"].m_sb, sensor_from_body([0.001, 0.7071, -0.7071]))
    scn.flight_model["star_tracker_boresight_sbc"] = [0.0, 1.0, -1.0]
    _, app = build_flight(cat, scn)
    assert np.allclose(app.d["str"].m_sb, sensor_from_body([0.0, 1.0, -1.0]))
