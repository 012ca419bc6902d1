"""The Python API (tools/api.py) and `adcs sim` on top of it: tables, overrides, the first and the
last lines, --json, and the same bus log from either entry."""
import gzip
import json

import pandas as pd
import pytest

from tools import api
from tools.commands.cli import main


def test_overrides_take_dotted_and_nested_forms_and_refuse_a_bare_key():
    assert api.scenario_overrides({"adcs.CTRL_WN": 0.1, "window.1.approach_s": 60.0,
                                   "magnetometer": {"noise_sigma_nt": 800.0}}) == {
        "adcs": {"CTRL_WN": 0.1}, "window.1": {"approach_s": 60.0}, "magnetometer": {"noise_sigma_nt": 800.0}}
    with pytest.raises(ValueError, match="expected 'section.key'"):
        api.scenario_overrides({"CTRL_WN": 0.1})


def test_a_bad_override_is_refused_by_name_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match="noise_sigma_nt"):
        api.run("sensors", duration=1.0, overrides={"magnetometer.noise_sigma_nt": -1.0}, out=tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_wheel_step_run_returns_its_truth_table_and_keeps_the_folder(tmp_path):
    r = api.run("wheel-step", duration=3.0, out=tmp_path / "w", bus_log="text")
    assert isinstance(r.truth, pd.DataFrame) and r.telemetry.empty
    assert list(r.truth.columns) == ["t_s", "speed_rpm_x", "speed_rpm_y", "speed_rpm_z"]
    assert len(r.truth) == 600 and r.truth["t_s"].iloc[-1] == pytest.approx(2.995)
    assert r.summary["simulated_s"] == 3.0 and r.wall_s > 0 and r.setup_s >= 0
    assert {"summary.json", "truth.csv", "bus.log", "wheel_steps.png"} <= set(r.files)
    assert not (tmp_path / "w" / ".adcs.lock").exists()


def test_the_cli_and_the_api_give_the_same_bus_log_and_the_cli_says_what_it_runs(tmp_path, capsys):
    api.run("wheel-step", duration=2.0, out=tmp_path / "api", bus_log="text")
    assert main(["sim", "--scenario", "wheel-step", "--duration", "2", "--bus-log", "text",
                 "--out", str(tmp_path / "cli")]) == 0
    captured = capsys.readouterr()
    assert (tmp_path / "api" / "bus.log").read_bytes() == (tmp_path / "cli" / "bus.log").read_bytes()
    first = captured.err.splitlines()[0]
    assert first.startswith("adcs sim: wheel-step, seed 1, 2 s simulated, lockstep; results in ")
    assert "expect about" in first
    last = captured.out.strip().splitlines()[-1]
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert last.startswith("adcs sim: wheel-step: 2 s simulated in ") and f"({summary['real_time_factor']}x" in last


def test_sim_json_prints_the_summary_with_where_and_how_long(tmp_path, capsys):
    assert main(["sim", "--scenario", "wheel-step", "--duration", "1", "--bus-log", "gz", "--json",
                 "--out", str(tmp_path / "j")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["out"] == str(tmp_path / "j") and out["simulated_s"] == 1.0 and out["wall_s"] > 0
    on_disk = json.loads((tmp_path / "j" / "summary.json").read_text())
    assert {k: v for k, v in out.items() if k not in ("out", "wall_s", "setup_s")} == on_disk
    head = gzip.decompress((tmp_path / "j" / "bus.log.gz").read_bytes()).decode().split("\n", 1)[0]
    assert head.split()[1] == "adcs"                  # the run's channel


def test_sensors_run_gives_the_decoded_frames_as_one_table(tmp_path):
    r = api.run("sensors", duration=2.0)
    assert r.out is None and not r.truth.empty
    assert {"MAG_DATA", "FSS_DATA"} <= set(r.telemetry["frame"])


def test_the_announcement_estimates_from_the_typical_speed():
    scn = api.load("mission", duration=400.0)
    text = api.announcement(scn, api.Path("out/x"))
    expected = api.TYPICAL_SETUP_S["mission"] + 400.0 / api.TYPICAL_SPEED["mission"]
    assert f"expect about {expected:.0f} s here" in text and "400 s simulated" in text
    assert "real time x2" in api.announcement(scn, api.Path("o"), realtime=True, speed=2.0)
