"""`adcs seeds`: its argument types and its table (the runs themselves are the mission's)."""
import argparse

import pytest

from tools.commands.cli import index_list
from tools.commands.seeds_cmd import override, table


def test_seed_and_run_lists():
    assert index_list("1-10") == list(range(1, 11))
    assert index_list("3,1,2-4") == [1, 2, 3, 4]
    for bad in ("x", "5-2", "-1", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            index_list(bad)


def test_overrides_read_toml_values():
    assert override("adcs.CTRL_FAST=0") == ("adcs", "CTRL_FAST", 0)
    assert override("star_tracker.star_choice=\"brightest\"") == ("star_tracker", "star_choice", "brightest")
    assert override("star_tracker.roll_sigma_deg=0.1") == ("star_tracker", "roll_sigma_deg", 0.1)
    assert override("window.2.approach_s=120") == ("window.2", "approach_s", 120)
    with pytest.raises(argparse.ArgumentTypeError):
        override("CTRL_FAST=0")


def test_window_overrides_reach_the_scenario_and_bad_ones_are_named():
    from tools import scenario
    scn = scenario.load("mission", {"window.2": {"approach_s": 100.0}})
    assert scn.windows[1]["approach_s"] == 100.0 and scn.windows[0]["approach_s"] != 100.0
    with pytest.raises(ValueError, match="window.1 .. window.2"):
        scenario.load("mission", {"window.3": {"approach_s": 100.0}})


def test_table_has_median_worst_and_the_pass_count():
    rows = [{"seed": s, "imaging.pointing_error_arcsec_p95": p, "imaging.stability_arcsec_s_p95": 3.0,
             "imaging.knowledge_error_arcsec_p95": 10.0, "knowledge_error_arcsec_p95_nominal": 50.0}
            for s, p in ((1, 20.0), (2, 80.0), (3, 40.0))]
    md = table(rows, ["imaging"])
    assert "| **median** | 40.0 | 3.0 | 10.0 | 50.0 |" in md
    assert "| **worst** | 80.0 | 3.0 | 10.0 | 50.0 |" in md
    assert "2 of 3 seeds meet every limit." in md
