"""The telemetry page (`adcs tlm serve`): its bounded store, the replay sources, the command's bad
input, and a real headless Chromium on the page of a running mission, whose shown values must
agree with the telemetry recorded in the same run."""
from __future__ import annotations

import math
import threading
import time
import tracemalloc

import pytest

from bus.catalogue import default_catalogue
from flightsw.tmtc import dialect
from flightsw.tmtc.keys import write_new_key
from flightsw.tmtc.link import MavlinkLink
from tools import scenario
from tools.commands import cli
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem
from tools.ground.station import read_tlog
from tools.ground.telemetry_page import browser, sources
from tools.ground.telemetry_page.server import PageServer
from tools.ground.telemetry_page.store import POINTING_LIMIT_ARCSEC, TelemetryStore

MOD = dialect.load()
NAMES = dialect.mode_names()
NOMINAL = next(v for v, n in NAMES.items() if n == "NOMINAL")
IMAGING = next(v for v, n in NAMES.items() if n == "IMAGING")


def _wheels(ms: int, rpm: float):
    return MOD.MAVLink_adcs_wheels_message(ms, [rpm, -rpm, 0.5], [rpm, rpm, rpm], [0, 0, 0], [2, 2, 2],
                                           [0, 0, 0], 1.0)


def _estimator(ms: int, err_deg: float):
    nan = math.nan
    return MOD.MAVLink_adcs_estimator_message(ms, [0, 0, 0, 1], [0, 0, 0], [0] * 6, 0.01, nan, err_deg, 0.0,
                                              1, 1, 0, 1)


def _heartbeat(mode: int):
    return MOD.MAVLink_heartbeat_message(MOD.MAV_TYPE_SPACECRAFT_ORBITER, MOD.MAV_AUTOPILOT_GENERIC, 1, mode,
                                         MOD.MAV_STATE_ACTIVE, 3)


def _feed(store: TelemetryStore, seconds: float, hz: float = 50.0, start_s: float = 0.0) -> None:
    """``seconds`` of 50 Hz wheel and estimator streams, a heartbeat a second."""
    n = int(seconds * hz)
    for i in range(n):
        ms = int(round((start_s + i / hz) * 1000))
        store.ingest(_wheels(ms, float(i % 1000)), 1.0e9 + ms / 1000)
        store.ingest(_estimator(ms, 0.01), 1.0e9 + ms / 1000)
        if i % int(hz) == 0:
            store.ingest(_heartbeat(NOMINAL), 1.0e9 + ms / 1000)


def test_store_keeps_modes_as_bands_and_the_limit_only_in_the_passes():
    store = TelemetryStore(mode_names=NAMES)
    store.ingest(_heartbeat(NOMINAL), 0.0)                 # no simulation time yet: no sample
    assert store.modes == []
    store.ingest(_estimator(1000, 0.02), 1.0)
    store.ingest(_heartbeat(NOMINAL), 1.1)
    store.ingest(_estimator(2000, 0.02), 2.0)
    store.ingest(_heartbeat(IMAGING), 2.1)
    store.ingest(_estimator(3000, 0.01), 3.0)
    store.ingest(_heartbeat(IMAGING), 3.1)
    assert store.modes == [(1.0, 2.0, "NOMINAL"), (2.0, 3.0, "IMAGING")]
    rows = list(store.series["att_error"].rows)
    assert math.isnan(rows[0][3]) and math.isnan(rows[1][3]) and rows[2][3] == POINTING_LIMIT_ARCSEC
    assert rows[2][1] == pytest.approx(36.0, abs=1e-4)      # 0.01 deg as float32, in arcsec
    assert store.now.mode == "IMAGING" and store.now.t_sim == 3.0


def test_store_is_bounded_and_readers_get_only_what_is_new():
    store = TelemetryStore(capacity=100, mode_names=NAMES)
    _feed(store, 1.0)
    wheels = store.series["wheels"]
    rows, cursor = wheels.since(0)
    assert len(rows) == 50 and cursor == 50
    _feed(store, 4.0, start_s=1.0)
    rows, cursor = wheels.since(cursor)
    assert len(rows) == 100 and cursor == 250 and len(wheels.rows) == 100   # only what the ring still holds
    assert rows[-1][0] == pytest.approx(4.98)
    assert wheels.since(cursor) == ([], 250)


def test_store_memory_stays_at_its_bound_past_ten_minutes_of_50_hz():
    """The bound: ten minutes of 50 Hz streams fill the ring; ten more must not add to it."""
    store = TelemetryStore(capacity=30_000, mode_names=NAMES)
    _feed(store, 600.0)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    _feed(store, 600.0, start_s=600.0)
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    assert len(store.series["wheels"].rows) == 30_000
    assert grown < 1 << 20, f"the store grew {grown} bytes past its capacity"


def test_run_folder_replay_reads_truth_and_events(tmp_path):
    (tmp_path / "telemetry.csv").write_text(
        "t_s,mode,knowledge_err_arcsec,sigma_att_deg,control_err_arcsec,pointing_err_arcsec,wheel_rpm,mtq_counts\n"
        '1.0,SAFE,500,0.1,0.0,nan,"[0.0, 0.0, 0.0]","[10, -5, 0]"\n'
        '2.0,IMAGING,20,0.005,30,40,"[100.0, -50.0, 25.0]","[0, 0, 0]"\n')
    (tmp_path / "truth.csv").write_text(
        "t_s,w_true_x,w_true_y,w_true_z,w_target_x,w_target_y,w_target_z\n2.0,1e-5,0,0,0,0,0\n")
    (tmp_path / "summary.json").write_text('{"events": [{"t_s": 1.5, "name": "MODE_CHANGE", '
                                           '"severity": "INFO", "text": "mode IMAGING"}]}')
    store = TelemetryStore(mode_names=NAMES)
    sources.load_run(store, tmp_path)
    assert [m[2] for m in store.modes] == ["SAFE", "IMAGING"]
    assert list(store.series["knowledge"].rows)[1] == (2.0, 20.0, 40.0)
    (t, stab, limit), = store.series["stability"].rows
    assert stab == pytest.approx(1e-5 * 206264.806, rel=1e-6) and limit == 7.0
    assert list(store.events) == [(1.5, "INFO", "MODE_CHANGE: mode IMAGING")]
    assert math.isnan(list(store.series["att_error"].rows)[0][1])          # SAFE: no control error
    with pytest.raises(FileNotFoundError, match="expected a run folder"):
        sources.load_run(TelemetryStore(), tmp_path / "missing")


@pytest.mark.parametrize("argv, needle", [
    (["--port", "70000"], "port number 0..65535"),
    (["--replay", "/nonexistent/run"], "no such tlog"),
    (["--replay", ".", "--tlog", "x.tlog"], "nothing new to record"),
    (["--duration", "-1"], "--duration"),
])
def test_bad_input_is_one_line_and_exit_2(argv, needle, capsys):
    try:
        code = cli.main(["tlm", "serve", *argv])
    except SystemExit as exc:                      # argparse's own refusal of a bad value
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err


# ---------------------------------------------------------------------- a real browser on a real run
QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0},
         "scenario": {"duration_s": 600.0}}
PACE_S = 0.002                  # wall seconds per 5 ms tick (2.5x real time) until the browser has looked


@pytest.fixture
def paced_mission(can_bus_options, tmp_path):
    scn = scenario.load("mission", QUIET)
    scn.windows.clear()
    nodes, app = build_flight(default_catalogue(), scn)
    key = write_new_key(tmp_path / "link.key")
    link = MavlinkLink(app, "udpin:127.0.0.1:0", key)
    nodes.append(link)
    ps = PlantSystem(scn, can_bus_options["interface"], can_bus_options["channel"], flight_nodes=nodes)
    link.host = ps.fsw
    stop = threading.Event()

    def pace(tick):
        if stop.is_set():
            raise _Stop                               # end the run: the page has been read
        time.sleep(PACE_S)

    th = threading.Thread(target=lambda: _quietly(ps.run, pace), daemon=True)
    th.start()
    yield key, f"udpout:127.0.0.1:{link.port}"
    stop.set()
    th.join(60)
    link.close()


class _Stop(Exception):
    pass


def _quietly(run, pace):
    try:
        run(on_tick=pace)
    except _Stop:
        pass


@pytest.mark.skipif(browser.find_browser() is None,
                    reason="no Chromium with chromedriver here (Debian: apt-get install chromium chromium-driver)")
def test_headless_browser_shows_live_values_that_agree_with_the_recorded_telemetry(paced_mission, tmp_path):
    key, link_url = paced_mission
    store = TelemetryStore(mode_names=NAMES)
    tlog = tmp_path / "page.tlog"
    feed = sources.LiveFeed(store, link_url, key, tlog)            # signed, as the ground station is
    server = PageServer(store, replay=False)
    url = server.start()
    feed.start()
    try:
        deadline = time.monotonic() + 60
        while store.now.mode != "NOMINAL" and time.monotonic() < deadline:
            time.sleep(0.2)
        assert store.now.mode == "NOMINAL", "the page's feed never saw NOMINAL"
        driver = browser.open_page(url)
        try:
            first = browser.shown_values(driver)
            time.sleep(3.0)
            second = browser.shown_values(driver)
            assert float(second["t-sim"]) > float(first["t-sim"]), "the page's values do not update"
            feed.stop()
            feed.join(5)
            time.sleep(2.5)                              # two update periods after the last packet
            shown = browser.shown_values(driver)
            text = browser.shown_text(driver)
        finally:
            driver.quit()
    finally:
        feed.stop()
        feed.join(5)
        server.stop()
    last = {}
    for _wall, m in read_tlog(tlog):
        last[m.get_type()] = m
    assert shown["mode"] == NAMES[last["HEARTBEAT"].custom_mode] == "NOMINAL"
    assert float(shown["speed-x"]) == pytest.approx(last["ADCS_WHEELS"].speed_rpm[0], abs=0.05)
    assert float(shown["att-error"]) == pytest.approx(last["ADCS_ESTIMATOR"].att_error_deg * 3600.0, abs=0.05)
    assert float(shown["t-sim"]) == pytest.approx(max(m.time_boot_ms for m in last.values()
                                                      if hasattr(m, "time_boot_ms")) / 1000.0, abs=0.005)
    assert shown["mode"] in text and shown["speed-x"] in text            # rendered, not only in the model
