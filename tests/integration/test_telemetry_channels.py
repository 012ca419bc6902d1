"""Every telemetry channel the ADCS application declares holds a value of its declared type through a
run (stored and derived), and the ground link builds every stream from those declarations alone."""
import math

from bus.contract import TICKS_PER_S
from flightsw.adcs.app import AdcsApp
from flightsw.component import Component
from flightsw.tmtc.link import MavlinkLink
from flightsw.tmtc.streams import STREAMS
from tools.composition import mission_run
from tools import scenario


def test_channels_keep_their_types_through_a_mission_start(tmp_path, can_bus_options):
    scn = scenario.load("mission", {"scenario": {"duration_s": 150.0}})
    scn.windows.clear()
    problems, seen = [], {}

    def setup(system, app):
        def each_tick(tick):
            if tick % TICKS_PER_S == TICKS_PER_S - 1:
                problems.extend(app.channel_problems())
                seen.update({c.name: app.channel(c.name) for c in app.CHANNELS})
        return each_tick

    mission_run.run(scn, tmp_path, can_bus_options["interface"], can_bus_options["channel"], None,
                    setup=setup, bus_log="none")
    assert problems == []
    assert seen["EKF_INIT"] is True and not any(math.isnan(x) for x in seen["Q_EST"] + seen["EKF_COV_DIAG"])
    assert "MAG" in seen["SENSORS_VALID"] and not any(math.isnan(x) for x in seen["WHEEL_SPEED_RPM"])


class DeclarationsOnly(Component):
    """The application's declarations and nothing else: no drivers, no estimator, no modes."""
    PARAMS, EVENTS, COMMANDS = AdcsApp.PARAMS, AdcsApp.EVENTS, AdcsApp.COMMANDS
    CHANNELS = tuple(type(c)(c.name, c.unit, c.doc, c.type) for c in AdcsApp.CHANNELS)   # all stored


def test_the_link_needs_nothing_but_the_declarations():
    app = DeclarationsOnly()
    app.tlm.update(ADCS_MODE=2, Q_EST=[0.0, 0.0, 0.6, 0.8], W_EST=[1e-3, 0.0, 0.0], EKF_INIT=True, GATED=300,
                   WHEEL_DUTY=[-40000, 5, 0], MTQ_COUNTS=[80, -80, 3], SENSORS_VALID="MAG+STR", SENSORS_USED="MAG")
    link = MavlinkLink(app, "udpin:127.0.0.1:0", bytes(range(32)))
    try:
        msgs = {builder: getattr(link.telemetry, builder)() for _, _, _, builder in STREAMS}
    finally:
        link.close()
    assert msgs["heartbeat"].custom_mode == 2
    assert (msgs["attitude"].q1, msgs["attitude"].q4) == (0.8, 0.6)
    assert msgs["wheels"].duty[0] == -32768 and list(msgs["torquers"].on_time) == [80, -80, 3]
    assert msgs["sensors"].valid == 1 | 8 and msgs["sensors"].used == 1
    assert msgs["estimator"].gated == 255 and msgs["estimator"].initialised == 1
    app.emit(1.0, "FAULTS_CLEARED")
    assert link.texts.queue[-1] == (6, "FAULTS_CLEARED: faults cleared by command")
