"""Each fault of the FDIR table triggers its response, through the bus (flight software against the
plant, lockstep). The runs start at the nominal attitude so the ADCS reaches NOMINAL within seconds."""

import math

import pytest

from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]},
         "adcs": {"DETUMBLE_HOLD_S": 5.0, "STALE_S": 2.0, "HB_TIMEOUT_S": 2.0}}


def system(duration_s, can_bus_options, **extra):
    over = {k: dict(v) for k, v in QUIET.items()}
    for section, values in extra.items():
        over.setdefault(section, {}).update(values)
    over["scenario"] = {"duration_s": duration_s}
    scn = scenario.load("mission", over)
    scn.windows.clear()
    nodes, app = build_flight(default_catalogue(), scn)
    ps = PlantSystem(scn, can_bus_options["interface"], can_bus_options["channel"], flight_nodes=nodes)
    return ps, app


def events(app, name):
    return [e for e in app.events if e.name == name]


def silence_after(ps, host, node, t_s):
    """Drop a node from its host at t_s (it stops sending: a dead device)."""
    def on_tick(tick):
        if tick == round(t_s / TICK_S) and node in host.nodes:
            host.nodes.remove(node)
    return on_tick


def test_nominal_baseline_has_no_fault(can_bus_options):
    ps, app = system(60.0, can_bus_options)
    ps.run()
    assert app.modes.mode == "NOMINAL"
    assert not [e for e in app.events if e.severity in ("WARNING", "ERROR")]


def test_stale_sensor_is_excluded_and_restored_node_silent(can_bus_options):
    ps, app = system(60.0, can_bus_options)
    fss = ps.sensors["fss"]
    ps.run(on_tick=silence_after(ps, ps.plant, fss, 20.0))
    excluded = [e for e in events(app, "SENSOR_EXCLUDED") if "FSS" in e.text]
    assert excluded and 20.0 < excluded[0].t_s < 24.0
    assert any("FSS" in e.text for e in events(app, "NODE_SILENT"))
    assert app.modes.mode == "NOMINAL"                       # estimation goes on without it
    assert "FSS" not in app.tlm["SENSORS_USED"]


def test_silent_wheel_controller_sends_the_adcs_to_safe(can_bus_options):
    ps, app = system(60.0, can_bus_options)
    rwc = next(n for n in ps.fsw.nodes if getattr(n, "name", "") == "RWC_Y")
    ps.run(on_tick=silence_after(ps, ps.fsw, rwc, 30.0))
    silent = [e for e in events(app, "NODE_SILENT") if "RWC_Y" in e.text]
    assert silent and 30.0 < silent[0].t_s < 34.0
    assert app.modes.mode == "SAFE"
    assert app.modes.history[-1][2] == "node RWC_Y silent"


def test_saturated_wheel_requests_momentum_dumping(can_bus_options):
    # the wheel starts near the motor's 4300 rpm top speed; the threshold is lowered to where it settles
    ps, app = system(30.0, can_bus_options, spacecraft={"initial_wheel_speed_rpm": [4000.0, 0.0, 0.0]},
                     adcs={"WHEEL_SAT_RPM": 3000.0})
    ps.run()
    sat = events(app, "WHEEL_SATURATED")
    assert sat and "wheel X" in sat[0].text
    assert app.fdir.state.dump_requested


def test_biased_magnetometer_makes_the_estimator_diverge_then_safe(can_bus_options):
    ps, app = system(120.0, can_bus_options, magnetometer={"bias_sbc_nt": [15000.0, -15000.0, 0.0]})
    ps.run()
    div = events(app, "ESTIMATOR_DIVERGED")
    assert div, [e.text for e in app.events]
    assert "re-initialise" in div[0].text                  # the first: re-initialised, mission continues
    assert len(div) >= 2 and "safe mode" in div[1].text and div[1].t_s - div[0].t_s < 300.0
    to_safe = [h for h in app.modes.history if h[2] == "estimator diverged twice"]
    assert to_safe and to_safe[0][1] == "SAFE" and to_safe[0][0] >= div[1].t_s - 0.1    # then SAFE, by that rule


def test_a_reinitialised_estimator_fires_no_coil_and_holds_the_wheels(can_bus_options):
    """The first divergence re-initialises the EKF in NOMINAL: while there is no estimate the coils
    stay off (B-dot is SAFE's) and the wheels are held at their speeds of that moment (not sent
    back to the speeds SAFE held at boot)."""
    ps, app = system(120.0, can_bus_options, magnetometer={"bias_sbc_nt": [15000.0, -15000.0, 0.0]})
    coils, holds = [], []
    mtq_command, wheel_set = app.d["mtq"].command, app.d["wheel"].set

    def no_estimate():                      # a pointing mode's cycle without an estimate
        return app.modes.mode != "SAFE" and not app.ekf.initialised

    def mtq(counts):
        if no_estimate():
            coils.append(tuple(counts))
        mtq_command(counts)

    def wheel(axis, mode, value):
        if no_estimate() and mode == "speed":
            true_rpm = ps.spacecraft.gyro.wheel_speed_rad_s["XYZ".index(axis)] * 60.0 / (2.0 * math.pi)
            holds.append(abs(value - true_rpm))
        wheel_set(axis, mode, value)

    app.d["mtq"].command, app.d["wheel"].set = mtq, wheel
    ps.run()
    div = events(app, "ESTIMATOR_DIVERGED")
    first = next(h for h in app.modes.history if h[1] == "NOMINAL")
    assert div and div[0].t_s > first[0] and "re-initialise" in div[0].text, [e.text for e in app.events]
    assert coils and not any(any(c) for c in coils), coils
    assert holds and max(holds) < 20.0, holds


def test_torquer_test_fires_one_coil_through_the_bus_in_safe_only(can_bus_options):
    from flightsw.component import CommandRefused
    ps, app = system(8.0, can_bus_options, adcs={"DETUMBLE_HOLD_S": 600.0})   # stays in SAFE
    applied = []

    def on_tick(tick):
        if tick == 400:
            app.command("TORQUER_TEST", (1, -40))
        if tick % 200 == 10:
            applied.append(ps.torquer.applied)
    ps.run(on_tick=on_tick)
    assert (0, -40, 0) in applied                     # the plant's coil driver latched it
    with pytest.raises(CommandRefused, match="not allowed in mode NOMINAL"):
        app.command("TORQUER_TEST", (0, 10), mode="NOMINAL")


def test_a_frozen_magnetometer_is_excluded_as_frozen(can_bus_options):
    ps, app = system(40.0, can_bus_options, magnetometer={"fault": "stuck", "fault_at_s": 20.0})
    ps.run()
    frozen = events(app, "SENSOR_FROZEN")
    assert frozen and "MAG" in frozen[0].text and 20.0 < frozen[0].t_s < 23.0
    assert not ps.fsw.rejects                                   # the frames themselves are sound
    assert app.modes.mode == "NOMINAL" and "MAG" not in app.tlm["SENSORS_USED"]


def test_a_fine_sun_sensor_sending_nan_is_rejected_and_excluded(can_bus_options):
    ps, app = system(40.0, can_bus_options, fss={"fault": "nan", "fault_at_s": 20.0})
    ps.run()
    assert ps.fsw.rejects["out_of_range"] > 0
    excluded = [e for e in events(app, "SENSOR_EXCLUDED") if "FSS" in e.text]
    assert excluded and 20.0 < excluded[0].t_s < 24.0


def test_raised_wheel_friction_is_reported_and_a_seized_wheel_sends_the_adcs_to_safe(can_bus_options):
    ps, app = system(40.0, can_bus_options, wheel={"coulomb_friction_nm": 0.002})
    ps.run()
    assert events(app, "WHEEL_FRICTION_HIGH") and not events(app, "WHEEL_SEIZED")
    assert app.modes.mode == "NOMINAL"
    ps, app = system(40.0, can_bus_options, wheel={"seized_axes": "Y"})
    ps.run()
    seized = events(app, "WHEEL_SEIZED")
    assert seized and "wheel Y" in seized[0].text
    assert app.modes.mode == "SAFE" and app.modes.history[-1][2] == "wheel Y seized"
