from flightsw.adcs.fdir import Fdir, FdirLimits

LIMITS = FdirLimits(wheel_saturation_rpm=5000.0, wheel_limit_rpm=5800.0, friction_limit_nm=1e-3, seized_nm=3e-3,
                    diverge_window_s=300.0)


def make():
    events = []
    f = Fdir(lambda t, name, **kw: events.append((t, name, kw)), LIMITS)
    return f, events


OK = {"MAG": True, "CSS": True, "FSS": True, "STR": True}
WHEELS = {"X": 1000.0, "Y": 0.0, "Z": -500.0}


def test_stale_sensor_is_excluded_then_restored():
    f, events = make()
    s = f.check(1, dict(OK, FSS=False), set(), WHEELS, True)
    assert s.excluded == {"FSS"} and events[-1][1] == "SENSOR_EXCLUDED"
    s = f.check(2, OK, set(), WHEELS, True)
    assert s.excluded == set() and events[-1][1] == "SENSOR_RESTORED"
    assert s.first_detect_s["sensor_FSS"] == 1


def test_silent_wheel_controller_means_safe_while_it_lasts():
    f, events = make()
    s = f.check(1, OK, {"RWC_Y"}, WHEELS, True)
    assert s.safe_reason == "node RWC_Y silent" and ("NODE_SILENT" in [e[1] for e in events])
    s = f.check(2, OK, set(), WHEELS, True)
    assert s.safe_reason is None and events[-1][1] == "NODE_BACK"


def test_silent_sensor_node_is_excluded_not_safe():
    f, _ = make()
    s = f.check(1, OK, {"STR"}, WHEELS, True)
    assert s.safe_reason is None and "STR" in s.excluded


def test_saturated_wheel_requests_dumping_and_over_limit_means_safe():
    f, events = make()
    s = f.check(1, OK, set(), dict(WHEELS, X=5200.0), True)
    assert s.dump_requested and s.safe_reason is None and events[-1][1] == "WHEEL_SATURATED"
    s = f.check(2, OK, set(), dict(WHEELS, X=5900.0), True)
    assert s.safe_reason == "wheel X over limit"
    s = f.check(3, OK, set(), dict(WHEELS, X=2000.0), True)
    assert not s.dump_requested and events[-1][1] == "DUMP_DONE" and s.safe_reason is None


def test_estimator_divergence_reinitialises_then_safes_on_repeat():
    f, events = make()
    s = f.check(10, OK, set(), WHEELS, False)
    assert s.reinitialise and s.safe_reason is None
    s = f.check(11, OK, set(), WHEELS, True)
    assert not s.reinitialise
    s = f.check(100, OK, set(), WHEELS, False)
    assert s.safe_reason == "estimator diverged twice"
    s = f.check(500, OK, set(), WHEELS, True)             # healthy past the window: safe released
    assert s.safe_reason is None


def test_an_open_coil_is_reported_once():
    f, events = make()
    f.check(1, OK, set(), WHEELS, True, (False, True, False))
    f.check(2, OK, set(), WHEELS, True, (False, True, False))
    assert [e[1] for e in events].count("TORQUER_COIL_OPEN") == 1 and f.state.open_coils == {"Y"}


def test_a_frozen_sensor_is_excluded_with_its_own_event_and_restored_when_it_moves():
    f, events = make()
    f.check(1, OK, set(), WHEELS, True, frozen={"MAG"})
    assert f.state.excluded == {"MAG"} and [e[1] for e in events] == ["SENSOR_FROZEN"]
    f.check(2, OK, set(), WHEELS, True)
    assert not f.state.excluded and events[-1][1] == "SENSOR_RESTORED"


def test_raised_friction_is_reported_once_and_a_seized_wheel_means_safe_until_cleared():
    f, events = make()
    f.check(1, OK, set(), WHEELS, True, wheel_friction_nm={"X": 0.5e-3, "Y": 0.0, "Z": 0.0})
    assert not events
    for t in (2, 3):
        f.check(t, OK, set(), WHEELS, True, wheel_friction_nm={"X": -1.5e-3, "Y": 0.0, "Z": 0.0})
    assert [e[1] for e in events] == ["WHEEL_FRICTION_HIGH"] and f.state.safe_reason is None
    f.check(4, OK, set(), WHEELS, True, wheel_friction_nm={"X": 0.0, "Y": 4e-3, "Z": 0.0})
    assert [e[1] for e in events][-2:] == ["WHEEL_FRICTION_HIGH", "WHEEL_SEIZED"]
    f.check(5, OK, set(), WHEELS, True, wheel_friction_nm={"X": 0.0, "Y": 0.0, "Z": 0.0})
    assert f.state.safe_reason == "wheel Y seized"            # latched: a held wheel reads no friction
    f.clear(6)
    f.check(7, OK, set(), WHEELS, True, wheel_friction_nm={"X": 0.0, "Y": 0.0, "Z": 0.0})
    assert f.state.safe_reason is None
