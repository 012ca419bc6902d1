"""Flight software and plant as two OS processes (`adcs fsw`, `adcs plant`) on a socketcand hub on
127.0.0.1, against the same scenario run in one process.

What crosses processes is only CAN frames through TCP; the run is lockstep, so it must come out
exactly as in one process. Every application frame carries an alive counter, SYNC carries the tick:
a frame lost, delayed past its tick, duplicated or reordered on the transport shows up in the
receivers' counter_skipped / counter_repeated counts (printed by each process at exit), a lost SYNC
or TICK_DONE also as a gap in the bus log, and a late one as different results from the
in-process run. So zero rejects, a complete log and identical results mean no undetected loss.
"""
from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import can
import pytest

from bus.catalogue import default_catalogue
from bus.socketcand_hub import LOOPBACK, SocketcandHub
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

pytestmark = pytest.mark.two_process

SCENARIO = Path(__file__).with_name("quiet_start.toml")
ROOT = Path(__file__).resolve().parents[2]
CHANNEL = "can0"
CONNECT_TIMEOUT_S = 30.0
RUN_TIMEOUT_S = 90.0
SYNC, TICK_DONE_OBC, TICK_DONE_PLANT = "SYNC", "TICK_DONE_OBC", "TICK_DONE_PLANT"


def adcs(side: str, port: int, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "tools.commands.cli", side, "--scenario", str(SCENARIO), "--interface", "socketcand",
           "--channel", CHANNEL, "--host", LOOPBACK, "--port", str(port), *extra]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen) -> tuple[int, dict, str]:
    """Exit code, the JSON report (empty for a killed process) and standard error."""
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    lines = out.strip().splitlines()
    if proc.returncode == -signal.SIGKILL:
        return proc.returncode, {}, err
    assert lines, f"no report on stdout; stderr: {err[-2000:]}"
    return proc.returncode, json.loads(lines[-1]), err


def stop(proc: subprocess.Popen | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait(5)


def counters(log: list[can.Message], cat, name: str) -> list[int]:
    spec = cat[name]
    return [spec.decode(m.data)[spec.counter_index] for m in log if m.arbitration_id == spec.frame_id]


def per_tick(log: list[can.Message]) -> list[Counter]:
    """The frames (id, data) between one SYNC and the next; order inside a tick may differ."""
    sync_id = default_catalogue()[SYNC].frame_id
    ticks: list[Counter] = [Counter()]
    for m in log:
        if m.arbitration_id == sync_id:
            ticks.append(Counter())
        ticks[-1][(m.arbitration_id, bytes(m.data))] += 1
    return ticks


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    """The reference: the same scenario with both hosts in one process on the lockstep bus."""
    out = tmp_path_factory.mktemp("one-process")
    scn = scenario.load(str(SCENARIO))
    nodes, app = build_flight(default_catalogue(), scn)
    ps = PlantSystem(scn, "lockstep", CHANNEL, log_path=out / "bus.log", flight_nodes=nodes)
    ps.run()
    return {"app": app, "system": ps, "log": list(can.LogReader(str(out / "bus.log"))),
            "log_bytes": (out / "bus.log").read_bytes()}


@pytest.fixture(scope="module")
def two_process(tmp_path_factory):
    logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)
    out = tmp_path_factory.mktemp("two-process")
    hub = SocketcandHub()
    port = hub.start()
    fsw = plant = None
    try:
        fsw = adcs("fsw", port)
        assert hub.wait_clients(1, CONNECT_TIMEOUT_S), "adcs fsw did not connect to the hub"
        plant = adcs("plant", port, "--out", str(out))
        plant_rc, plant_report, plant_err = finish(plant)
        fsw_rc, fsw_report, fsw_err = finish(fsw)
    finally:
        stop(plant)
        stop(fsw)
        hub.stop()
    return {"plant": (plant_rc, plant_report, plant_err), "fsw": (fsw_rc, fsw_report, fsw_err),
            "hub": hub.stats, "log": list(can.LogReader(str(out / "bus.log"))),
            "log_bytes": (out / "bus.log").read_bytes()}


def test_both_sides_finish_every_tick(two_process):
    for side in ("plant", "fsw"):
        rc, report, err = two_process[side]
        assert rc == 0, f"adcs {side} exited {rc}: {err[-2000:]}"
        assert report["error"] is None
    fsw = two_process["fsw"][1]
    assert fsw["ticks_done"] == fsw["ticks"]


def test_no_frame_lost_repeated_or_reordered(two_process):
    plant, fsw = two_process["plant"][1], two_process["fsw"][1]
    assert fsw["rejects"] == {}
    assert plant["rejects"] == {"plant": {}, "time_master": {}}
    assert two_process["hub"].dropped == 0 and two_process["hub"].bad_commands == 0


def test_bus_log_is_complete(two_process):
    cat = default_catalogue()
    log, plant = two_process["log"], two_process["plant"][1]
    ticks = list(range(plant["ticks"]))
    assert len(log) == plant["frames"]
    assert counters(log, cat, SYNC) == ticks
    assert counters(log, cat, TICK_DONE_OBC) == ticks
    assert counters(log, cat, TICK_DONE_PLANT) == ticks


def test_results_match_the_in_process_run(two_process, in_process):
    plant, fsw = two_process["plant"][1], two_process["fsw"][1]
    app, ps = in_process["app"], in_process["system"]
    assert fsw["mode"] == app.modes.mode == "NOMINAL"
    assert fsw["mode_history"] == [[round(t, 3), m, r] for t, m, r in app.modes.history]
    assert fsw["events"] == [[round(e.t_s, 3), e.name, e.severity] for e in app.events]
    assert plant["frames"] == ps.recorder.frames
    assert plant["q_bi"] == [float(x) for x in ps.truth.q_bi]            # bit for bit: lockstep
    assert plant["w_bi_sbc"] == [float(x) for x in ps.truth.w_bi_sbc]
    assert per_tick(two_process["log"]) == per_tick(in_process["log"])    # same frames in the same ticks


def test_the_bus_log_is_byte_identical_to_the_in_process_run(two_process, in_process):
    assert two_process["log_bytes"] == in_process["log_bytes"]


def test_at_sched_fifo_the_pair_still_writes_the_in_process_bus_log(tmp_path, in_process):
    """`--priority` (tools/realtime_priority.py) changes who waits how long, never what is on the bus;
    where SCHED_FIFO is refused the run says so in one line and goes on at normal priority."""
    (prc, plant, perr), (frc, fsw, ferr) = run_pair(tmp_path, "--priority", "1", plant_args=("--priority", "1"))
    assert prc == 0 and frc == 0, perr + ferr
    assert all("Traceback" not in err for err in (perr, ferr))
    assert (tmp_path / "bus.log").read_bytes() == in_process["log_bytes"]


LONG_S = "120"                   # a run that is interrupted long before its end
INTERRUPT_AFTER_BYTES = 50_000   # of bus log written: the run is well under way
REALTIME_S = "2"


def wait_for_log(path: Path, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while not (path.is_file() and path.stat().st_size > INTERRUPT_AFTER_BYTES):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the plant wrote no bus log"
        time.sleep(0.05)


def contiguous_syncs(path: Path) -> list[int]:
    """SYNC ticks of a bus log, which must read back whole."""
    ticks = counters(list(can.LogReader(str(path))), default_catalogue(), SYNC)
    assert ticks and ticks == list(range(len(ticks)))
    return ticks


def run_pair(tmp_path, *extra_fsw: str, plant_args=(), interrupt=None):
    """Hub, fsw, plant; ``interrupt(fsw, plant, log)`` is called once the run is under way."""
    hub = SocketcandHub()
    port = hub.start()
    fsw = plant = None
    try:
        fsw = adcs("fsw", port, *extra_fsw)
        assert hub.wait_clients(1, CONNECT_TIMEOUT_S), "adcs fsw did not connect to the hub"
        plant = adcs("plant", port, "--out", str(tmp_path), *plant_args)
        if interrupt is not None:
            wait_for_log(tmp_path / "bus.log", plant)
            interrupt(fsw, plant)
        return finish(plant), finish(fsw)
    finally:
        stop(plant)
        stop(fsw)
        hub.stop()


def test_realtime_pair_keeps_every_frame_and_reports_lateness(tmp_path):
    (prc, plant, perr), (frc, fsw, ferr) = run_pair(tmp_path, "--realtime", "--duration", REALTIME_S,
                                                    plant_args=("--realtime", "--duration", REALTIME_S))
    assert prc == 0 and frc == 0, perr + ferr
    assert fsw["ticks_done"] == fsw["ticks"] == plant["ticks"]
    assert fsw["rejects"] == {} and plant["rejects"] == {"plant": {}, "time_master": {}}
    assert contiguous_syncs(tmp_path / "bus.log") == list(range(plant["ticks"]))
    rt = plant["realtime"]
    assert rt["ticks"] == plant["ticks"]
    assert rt["lateness_ms_max"] >= rt["lateness_ms_p99"] >= rt["lateness_ms_p50"] >= 0
    from bus.clock import MAX_OVERRUN_EVENTS
    assert len(rt["overrun_events"]) == min(rt["overruns"], MAX_OVERRUN_EVENTS)
    # paced by the wall clock: SYNC(n-1) cannot leave before (n-1) ticks of wall time, whatever the load
    # (a lockstep run would be tens of times faster); a slow machine only lowers the factor
    n = plant["ticks"]
    assert plant["real_time_factor"] <= n / (n - 1) + 0.005


def test_a_crashed_flight_side_stops_the_plant_with_a_complete_log(tmp_path):
    def crash(fsw, plant):
        fsw.kill()
    (prc, plant, perr), (frc, _fsw, _e) = run_pair(tmp_path, "--duration", LONG_S,
                                                  plant_args=("--duration", LONG_S, "--timeout", "0.5"),
                                                  interrupt=crash)
    assert prc == 1 and "TICK_DONE_OBC" in plant["error"], perr
    ticks = contiguous_syncs(tmp_path / "bus.log")
    assert f"for tick {ticks[-1]} " in plant["error"]            # the log reaches the tick that failed
    assert plant["rejects"] == {"plant": {}, "time_master": {}}


def test_a_terminated_plant_leaves_a_complete_log_and_the_flight_side_stops(tmp_path):
    def terminate(fsw, plant):
        plant.send_signal(signal.SIGTERM)
    (prc, plant, perr), (frc, fsw, ferr) = run_pair(tmp_path, "--duration", LONG_S, "--idle-timeout", "1",
                                                    plant_args=("--duration", LONG_S), interrupt=terminate)
    assert prc == 143, perr
    assert len(contiguous_syncs(tmp_path / "bus.log")) < plant["ticks"]
    assert frc == 1 and "no frame" in fsw["error"]
    assert fsw["rejects"] == {}
