"""`adcs faults`: a campaign file runs, each fault is found (or the table says why not)."""
import csv

import pytest

from tools.commands.cli import main
from tools.commands import faults_cmd
from tools.campaigns.fault_campaign import DEFAULT_CAMPAIGN, load_campaign

def test_a_campaign_runs_and_finds_its_faults(tmp_path, capsys, fault_campaign):
    path = tmp_path / "campaign.toml"
    path.write_text(fault_campaign)
    assert main(["faults", "--campaign", str(path), "--out", str(tmp_path / "out"), "--duration", "30", "--quick", "--jobs", "2"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "out" / "faults.csv")))
    assert [r["fault"] for r in rows] == ["fault-free", "encoder frames lost", "wheel telemetry reordered",
                                          "torquer coil Z open", "star tracker silent"]
    assert rows[0]["detected"] == "no"
    assert all(r["detected"] == "yes" for r in rows[1:])
    assert "counter_skipped" in rows[1]["response"] and "TORQUER_COIL_OPEN" in rows[3]["response"]
    assert "frames reorder" in rows[2]["response"] and "counter_skipped" in rows[2]["response"]   # flight-side frames
    assert 0 < float(rows[4]["time_to_detect_s"]) < 4                 # heartbeat timeout 2 s
    md = (tmp_path / "out" / "faults.md").read_text()
    assert md.startswith("Quick run: the quiet start, 30 s") and "\n| fault | detected | time_to_detect_s | injected |" in md
    assert rows[4]["injected"] == "STR silent from 15 s" and rows[1]["injected"] == "drop 0.05 of RW_ENC_X from 0 s"
    assert rows[0]["detumble_time_s"] == ""                           # no tumble in the quiet start: not measured
    assert 0 < float(rows[0]["sun_tracking_error_deg_p95"]) < 1.0      # fine sun tracking from the start
    assert "\nfault-free: meets every limit it reached: sun_tracking_error_deg_p95" in md


def test_the_default_campaign_has_at_least_ten_checked_faults():
    assert len(load_campaign(None)) == len(DEFAULT_CAMPAIGN) >= 10


@pytest.mark.parametrize("text,match", [
    ('[[fault]]\nname = "x"\nkind = "melt"\n', "kind must be one of"),
    ('[[fault]]\nname = "x"\nkind = "bus"\nfault = "drop"\nframes = ["NOPE"]\nprobability = 0.1\n', "NOPE"),
    ('[[fault]]\nname = "x"\nkind = "bus"\nfault = "drop"\nframes = ["MAG_DATA"]\nprobability = 2.0\n', "probability"),
    ('[[fault]]\nname = "x"\nkind = "bus"\nfault = "drop"\nframes = []\nprobability = 0.1\n', "list of frame names"),
    ('[[fault]]\nname = "x"\nkind = "sensor"\nsensor = "gyro"\nmode = "stuck"\n', "sensor must be one of"),
    ('[[fault]]\nname = "x"\nkind = "sensor"\nsensor = "fss"\nmode = "melted"\n', "expected one of stuck, nan"),
    ('[[fault]]\nname = "x"\nkind = "device"\noverrides = { wheel = { seized_axes = "W" } }\n', "seized_axes"),
    ('[[fault]]\nname = "x"\nkind = "silence"\nnode = "STR"\ncolour = 1\n', "unknown key"),
    ('[[fault\n', "not valid TOML"),
])
def test_bad_campaigns_are_refused_naming_the_entry(tmp_path, text, match):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_campaign(path)


def test_a_timed_fault_after_the_run_s_end_is_not_flown(tmp_path):
    stuck = next(f for f in DEFAULT_CAMPAIGN if f["name"] == "star tracker stuck (valid solution)")
    row = faults_cmd.run_one("mission", True, 10.0, stuck, tmp_path / "r")
    assert row["detected"] == "not flown" and row["injected"] == (
        "not flown: star_tracker stuck from 15 s, after the run's 10 s")
    assert not (tmp_path / "r").exists()                       # nothing was run


def test_the_fault_free_row_is_judged_by_the_campaign_s_limits_on_what_it_reached():
    row = {"fault": "fault-free", "detumble_time_s": None, "sun_tracking_error_deg_p95": 1.747}
    assert faults_cmd.limits_line(row).startswith("fault-free: MISSES sun_tracking_error_deg_p95 1.747 (<= 1)")
    row["sun_tracking_error_deg_p95"] = 0.2
    line = faults_cmd.limits_line(row)
    assert line.startswith("fault-free: meets every limit it reached") and "Not evaluated (not reached): detumble_time_s" in line


def test_the_quick_start_is_at_rest_with_minus_y_on_the_sun():
    import numpy as np
    from flightsw.adcs import quaternion as quat
    from tools import scenario
    from tools.composition.plant_system import make_world
    over = faults_cmd.quiet_start("mission")
    w0 = make_world(scenario.load("mission")).snapshot(0.0)
    a_bi = quat.to_dcm(np.array(over["spacecraft"]["initial_q_bi"]))
    assert np.allclose(a_bi @ w0.sun_eci, [0.0, -1.0, 0.0], atol=1e-12)
    w_bi = (np.radians(over["spacecraft"]["initial_rate_orc_deg_s"])      # plant/spacecraft.py _initial_state
            + a_bi @ np.asarray(w0.dcm_eci_to_orc).T @ np.array([0.0, -w0.orbit_rate_rad_s, 0.0]))
    assert np.allclose(w_bi, 0.0, atol=1e-15)
