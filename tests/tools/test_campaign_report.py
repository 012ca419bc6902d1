"""A campaign that measured nothing must not read as a pass: NOT EVALUATED in stats.json, report.md,
the plots and the console; unmeasured figures empty (tools/campaigns/metrics.py, stats.py, report.py)."""
from __future__ import annotations

import json

from tools.campaigns import metrics, report, stats
from tools.campaigns.metrics import DEFAULT_REQUIREMENTS, Requirement
from tools.campaigns.store import _text

WINDOWS = [{"mode": "IMAGING"}, {"mode": "TARGET"}]


def _summary(modes: list[str]) -> dict:
    """A mission summary as mission_run.py writes it for a run cut short (no window reached)."""
    return {"mode_timeline": [{"mode": m, "start_s": 0.0, "end_s": 1.0} for m in modes], "windows": [],
            "detumble_time_s": None, "sun_tracking_error_deg_p95": None, "knowledge_error_arcsec_p95_nominal": None,
            "torquer_on_time_in_sunlight_s": 0.0, "wheel_speed_rpm_max": 0.0, "bus_load_pct": 11.8,
            "frames_rejected": {}}


def _rows(modes: list[str], n: int = 2) -> list[dict[str, str]]:
    m = metrics.flatten(_summary(modes), WINDOWS)
    return [{"run": str(k), "seed": str(k), "status": "ok", **{c: _text(v) for c, v in m.items()}} for k in range(n)]


def test_a_run_that_never_left_safe_has_no_figure_of_the_later_phases():
    safe = metrics.flatten(_summary(["SAFE"]), WINDOWS)
    assert all(safe[k] is None for k in metrics.AFTER_SAFE)
    assert safe["frames_rejected"] == 0 and safe["bus_load_pct"] == 11.8          # measured in SAFE too
    flown = metrics.flatten(_summary(["SAFE", "NOMINAL"]), WINDOWS)
    assert flown["wheel_speed_rpm_max"] == 0.0 and flown["safe_entries"] == 0


def test_a_requirement_no_run_measured_is_not_evaluated_anywhere(tmp_path):
    rows = _rows(["SAFE"])
    st = stats.campaign_stats(rows, metrics.names(WINDOWS), [], list(DEFAULT_REQUIREMENTS), full_length=False)
    by = {q["metric"]: q for q in st["requirements"]}
    for m in ("wheel_speed_rpm_max", "imaging.pointing_error_arcsec_p95", "detumble_time_s", "safe_entries"):
        assert by[m]["evaluated"] is False and by[m]["rate"] is None and by[m]["ci95"] is None
    assert by["frames_rejected"]["evaluated"] and by["frames_rejected"]["passed"] == 2
    assert set(stats.not_evaluated(st)) == {q.text() for q in DEFAULT_REQUIREMENTS if q.metric != "frames_rejected"}
    report.write(tmp_path, {"campaign": "t"}, rows, st, [])
    md = (tmp_path / "report.md").read_text()
    assert "| wheel_speed_rpm_max <= 3800 | FDIR: momentum dumping threshold | NOT EVALUATED" in md
    assert "No run fails a requirement." not in md and "9 of 10 NOT EVALUATED" in md
    assert "| wheel_speed_rpm_max | 0 | not measured |" in md
    assert [p.name for p in (tmp_path / "plots").iterdir()] == ["frames_rejected.png"]     # no CDF of nothing
    saved = json.loads((tmp_path / "stats.json").read_text())
    assert next(q for q in saved["requirements"] if q["metric"] == "wheel_speed_rpm_max")["evaluated"] is False


def test_a_measured_requirement_keeps_its_rate_and_interval():
    rows = [{"run": "0", "status": "ok", "m": "1.0"}, {"run": "1", "status": "ok", "m": "3.0"}]
    q = stats.pass_rate(rows, Requirement("m", max=2.0), True)
    assert q["evaluated"] and (q["passed"], q["runs"], q["rate"]) == (1, 2, 0.5) and len(q["ci95"]) == 2
