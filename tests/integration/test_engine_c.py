"""The C engine carries the 5 ms path bit-exactly: the same bus log, byte for byte, and the same
truth as the pure-Python path, same scenario and seed: on the wheel-step scenario (the whole slice
on the tick engine, tools/composition/wheel_engine.py, with either firmware; the truth: the rotor
speeds' analysis), the first 120 s of the default mission (tools/composition/mission_engine.py, with
either firmware) and the quiet start (tests/integration/quiet_start.toml, in process); the
mission's truth: the telemetry's true rates and errors, every digit."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from plant import c as twins
from tools.commands.cli import main

pytestmark = pytest.mark.skipif(twins.available() is not None, reason=f"C engine: {twins.available()}")
QUIET_START = str(Path(__file__).with_name("quiet_start.toml"))


def _sim(tmp_path: Path, engine: str, *args: str) -> tuple[Path, dict]:
    out = tmp_path / engine
    assert main(["sim", *args, "--engine", engine, "--bus-log", "text", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("args", [("--scenario", "wheel-step"), ("--scenario", "wheel-step", "--firmware", "c"),
                                  ("--duration", "120"), ("--duration", "120", "--firmware", "c"),
                                  ("--scenario", QUIET_START, "--interface", "lockstep", "--channel", "adcs")],
                         ids=["wheel-step", "wheel-step-c-firmware", "mission-120s", "mission-120s-c-firmware",
                              "quiet-start"])
def test_bus_log_and_truth_are_identical_on_either_engine(tmp_path, args):
    out_py, summary_py = _sim(tmp_path, "python", *args)
    out_c, summary_c = _sim(tmp_path, "c", *args)
    assert (summary_py["engine"], summary_c["engine"]) == ("python", "c")
    log_py, log_c = (out_py / "bus.log").read_bytes(), (out_c / "bus.log").read_bytes()
    assert len(log_c) > 500_000 and log_c == log_py
    for key in ("frames", "bus_load_pct", "frames_rejected"):
        assert summary_c[key] == summary_py[key]
    if args[1] == "wheel-step":                   # the test stand's truth: speeds, their analysis
        assert summary_c["closed_loop"] == summary_py["closed_loop"] and summary_c["open_loop"] == summary_py["open_loop"]
    else:
        tlm_py, tlm_c = (out_py / "telemetry.csv").read_text(), (out_c / "telemetry.csv").read_text()
        assert "rate_bo_true_deg_s" in tlm_c.splitlines()[0] and tlm_c.count("\n") > 15 and tlm_c == tlm_py
        assert summary_c["mode_timeline"] == summary_py["mode_timeline"]
