"""The flight ADCS against the plant through the bus: detumbling, sun tracking, the pointing
windows, and momentum dumping in eclipse only. Short runs: the default scenario's start for the
detumbling, and its passes re-timed (the orbit epoch moved) so each starts within a few minutes."""
import csv
import json
import math
from datetime import datetime, timedelta

import numpy as np
import pytest

from flightsw.adcs import quaternion as quat
from tools.composition import mission_run
from tools import scenario
from tools import api

EPOCH = datetime(2014, 8, 1, 3, 1, 16)
QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0}}


def run(tmp_path, can_bus_options, duration_s, windows=(), epoch_shift_s=0.0, **extra):
    over = {k: dict(v) for k, v in QUIET.items()} if extra.pop("quiet", True) else {}
    for section, values in extra.items():
        over.setdefault(section, {}).update(values)
    over["scenario"] = {"duration_s": duration_s}
    if epoch_shift_s:
        over["world"] = {"start_utc": (EPOCH + timedelta(seconds=epoch_shift_s)).isoformat() + "Z"}
    scn = scenario.load("mission", over)
    scn.windows[:] = list(windows)
    tmp_path.mkdir(parents=True, exist_ok=True)
    return mission_run.run(scn, tmp_path, can_bus_options["interface"], can_bus_options["channel"], None)


def test_detumbling_from_the_default_tumbling_start(tmp_path, can_bus_options):
    s = run(tmp_path, can_bus_options, 1300.0, quiet=False)
    modes = [m["mode"] for m in s["mode_timeline"]]
    assert modes[:2] == ["SAFE", "NOMINAL"] and s["mode_timeline"][1]["reason"] == "detumbled"
    assert s["detumble_time_s"] is not None and 200.0 < s["detumble_time_s"] < 1300.0
    assert s["sun_tracking_error_deg_p95"] is not None and s["sun_tracking_error_deg_p95"] < 1.0
    assert (tmp_path / "telemetry.csv").stat().st_size > 0 and (tmp_path / "rates.png").exists()


PASS = {"approach_s": 230.0, "fmc_factor": 4.0, "roll_deg": 0.0, "lat_deg": 0.0, "lon_deg": 0.0, "alt_m": 0.0}


@pytest.fixture(scope="module", params=[
    (dict(PASS, mode="IMAGING", start_s=40.0, end_s=330.0), 6550.0 - 300.0),
    (dict(PASS, mode="TARGET", start_s=40.0, end_s=330.0, lat_deg=-20.0, lon_deg=67.0), 7460.0 - 300.0),
], ids=["IMAGING", "TARGET"])
def pass_run(request, tmp_path_factory, can_bus_options):
    """A 340 s mission with one pass (60 s after its approach: a slew at the star tracker's pace
    needs up to 230 s, as in the default mission), its summary.json written as `adcs sim` writes
    it: (output folder, summary)."""
    window, shift = request.param
    out = tmp_path_factory.mktemp(window["mode"].lower())
    s = run(out, can_bus_options, 340.0, [window], epoch_shift_s=shift)
    s.pop("wall_s")
    api.write_summary(out, s)
    return out, s


def test_pointing_windows_meet_the_stability_requirement(pass_run):
    w = pass_run[1]["windows"][0]
    assert w["in_mode_fraction"] == 1.0 and w["samples"] > 1000
    # the seed's hard requirement is 72.8 arcsec/s; the thesis reports < 70 arcsec and < 7 arcsec/s,
    # which this emulator does not reach (knowledge-limited: see docs/results.md)
    assert w["stability_arcsec_s_p95"] < 72.8
    assert w["pointing_error_arcsec_p95"] < 300.0
    assert w["knowledge_error_arcsec_p95"] < 300.0


def test_truth_csv_recomputes_the_window_figures_of_summary_json(pass_run):
    """truth.csv alone (csv, numpy and the quaternion helpers) gives summary.json's window figures at
    its rounding; its quaternions and rates follow the documented convention (each row propagated
    with its rate reaches the next row's attitude, as flightsw/adcs/quaternion.py defines it)."""
    out, _ = pass_run
    summary = json.loads((out / "summary.json").read_text())
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(out / "truth.csv"))]
    arcsec = math.degrees(1.0) * 3600.0

    def vec(r, name, parts):
        return np.array([r[f"{name}_{c}"] for c in parts])

    for k, w in enumerate(summary["windows"]):
        mine = [r for r in rows if r["window"] == k]
        assert len(mine) == w["samples"] > 1000
        t = np.array([r["t_s"] for r in mine])
        assert w["start_s"] <= t.min() and t.max() < w["end_s"] and np.allclose(np.diff(t), 0.05)
        q_true = [vec(r, "q_true", "1234") for r in mine]
        q_target = [vec(r, "q_target", "1234") for r in mine]
        q_est = [vec(r, "q_est", "1234") for r in mine]
        pointing = np.array([quat.angle_rad(quat.error(qt, qb)) for qt, qb in zip(q_target, q_true)]) * arcsec
        stability = np.array([np.linalg.norm(vec(r, "w_true", "xyz") - vec(r, "w_target", "xyz"))
                              for r in mine]) * arcsec
        knowledge = np.array([quat.angle_rad(quat.error(qe, qb)) for qe, qb in zip(q_est, q_true)
                              if not np.isnan(qe).any()]) * arcsec
        assert knowledge.size > 1000
        assert round(float(np.percentile(pointing, 95)), 2) == w["pointing_error_arcsec_p95"]
        assert round(float(pointing.max()), 2) == w["pointing_error_arcsec_max"]
        assert round(float(np.percentile(stability, 95)), 3) == w["stability_arcsec_s_p95"]
        assert round(float(stability.max()), 3) == w["stability_arcsec_s_max"]
        assert round(float(np.percentile(knowledge, 95)), 2) == w["knowledge_error_arcsec_p95"]
        for a, b in zip(mine, mine[1:]):
            dt = b["t_s"] - a["t_s"]
            qb, qt = vec(a, "q_true", "1234"), vec(a, "q_target", "1234")
            w_t = quat.to_dcm(qt) @ quat.to_dcm(qb).T @ vec(a, "w_target", "xyz")     # body -> target axes
            for q, rate, nxt in ((qb, vec(a, "w_true", "xyz"), "q_true"), (qt, w_t, "q_target")):
                step = np.linalg.norm(rate) * dt
                assert quat.angle_rad(quat.error(quat.propagate(q, rate, dt), vec(b, nxt, "1234"))) < 0.01 * step


def test_momentum_dumping_happens_in_eclipse_only(tmp_path, can_bus_options):
    wheels = {"initial_wheel_speed_rpm": [2800.0, 0.0, 0.0], "initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}
    dark = run(tmp_path / "dark", can_bus_options, 200.0, epoch_shift_s=3200.0, spacecraft=wheels)
    lit = run(tmp_path / "lit", can_bus_options, 200.0, epoch_shift_s=1000.0, spacecraft=wheels)
    assert dark["torquer_on_time_in_sunlight_s"] == 0 and lit["torquer_on_time_in_sunlight_s"] == 0
    h_dark = [r["h_wheels_mnms"] for r in _rows(tmp_path / "dark")]
    h_lit = [r["h_wheels_mnms"] for r in _rows(tmp_path / "lit")]
    # after the first slew (the body's momentum then sits in the wheels)
    assert h_dark[-1] < h_dark[100] - 1.0          # dumped in eclipse
    assert abs(h_lit[-1] - h_lit[100]) < 1.0       # kept in sunlight
    assert any(any(r["mtq_counts"]) for r in _rows(tmp_path / "dark")[100:])
    lit_rows = _rows(tmp_path / "lit")      # coils applied in a period commanded in the previous cycle:
    assert not any(any(r["mtq_counts"]) for prev, r in zip(lit_rows, lit_rows[1:])   # skip SAFE's last
                   if r["mode"] == prev["mode"] == "NOMINAL")


def _rows(out):
    rows = list(csv.DictReader(open(out / "telemetry.csv")))
    for r in rows:
        r["h_wheels_mnms"] = float(r["h_wheels_mnms"] or 0.0)
        r["mtq_counts"] = json.loads(r["mtq_counts"])
    return rows


def test_the_mission_runs_in_real_time_in_one_process(tmp_path):
    """`adcs sim --realtime`: SYNC paced by the wall clock (here 4x), the lateness summary in summary.json."""
    from tools.commands.cli import main
    assert main(["sim", "--duration", "2", "--realtime", "--speed", "4", "--busy-wait", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    rt = s["realtime"]
    assert rt["ticks"] == 400 and rt["lateness_ms_max"] >= rt["lateness_ms_p99"] >= rt["lateness_ms_p50"] >= 0
    from bus.clock import MAX_OVERRUN_EVENTS
    assert len(rt["overrun_events"]) == min(rt["overruns"], MAX_OVERRUN_EVENTS)
    # paced, not lockstep-fast: SYNC(399) cannot leave before 399 ticks / 4 of wall time, however loaded
    # the machine (which only lowers the factor)
    assert s["real_time_factor"] <= 4 * 400 / 399 + 0.05
