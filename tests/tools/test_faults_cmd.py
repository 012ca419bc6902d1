"""`adcs faults`: a campaign file runs, each fault is found (or the table says why not)."""
import csv

import pytest

from tools.commands.cli import main
from tools.commands.faults_cmd import DEFAULT_CAMPAIGN, load_campaign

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
    assert (tmp_path / "out" / "faults.md").read_text().startswith("| fault | detected")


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
