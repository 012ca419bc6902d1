"""The C wheel firmware in the loop is bit-exact: the same bus log, byte for byte, as the Python
firmware on the wheel-step scenario, the start of the default mission and a quiet start that
reaches the torque commands of the pointing modes."""
from __future__ import annotations

import json

import pytest

from bus.catalogue import default_catalogue
from tools.composition import mission_run
from tools import scenario
from tools.commands.cli import main


def _sim(tmp_path, firmware: str, *args: str) -> tuple[bytes, dict]:
    out = tmp_path / firmware
    assert main(["sim", *args, "--firmware", firmware, "--bus-log", "text", "--out", str(out)]) == 0
    return (out / "bus.log").read_bytes(), json.loads((out / "summary.json").read_text())


def _modes(log: bytes, name: str) -> set[int]:
    spec = default_catalogue()[name]
    tag = f"{spec.frame_id:03X}#".encode()
    return {spec.unpack(bytes.fromhex(line.split(tag)[1].split()[0].decode()))[0]
            for line in log.splitlines() if tag in line}


@pytest.mark.parametrize("args", [("--scenario", "wheel-step"), ("--duration", "120")], ids=["wheel-step", "mission-120s"])
def test_bus_log_is_byte_identical_with_either_firmware(tmp_path, args):
    log_py, summary_py = _sim(tmp_path, "python", *args)
    log_c, summary_c = _sim(tmp_path, "c", *args)
    assert (summary_py["firmware"], summary_c["firmware"]) == ("python", "c")
    assert len(log_c) > 1_000_000 and log_c == log_py
    for key in ("frames", "bus_load_pct", "frames_rejected"):
        assert summary_c[key] == summary_py[key]
    if args[1] == "wheel-step":                       # duty, then speed commands on the test stand
        assert _modes(log_c, "RW_CMD_X") >= {1, 2}
        assert summary_c["closed_loop"] == summary_py["closed_loop"]


def test_torque_commands_of_the_pointing_modes_are_bit_exact(tmp_path):
    logs = {}
    for firmware in ("python", "c"):
        over = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]}, "adcs": {"DETUMBLE_HOLD_S": 5.0},
                "scenario": {"duration_s": 60.0}, "wheel": {"firmware": firmware}}
        scn = scenario.load("mission", over)
        scn.windows[:] = []
        out = tmp_path / firmware
        out.mkdir()
        summary = mission_run.run(scn, out, None, None, None, bus_log="text")
        assert summary["firmware"] == firmware
        logs[firmware] = (out / "bus.log").read_bytes()
    assert 3 in _modes(logs["c"], "RW_CMD_Y")         # torque mode reached (N Tw / Iw ramp in the firmware)
    assert logs["c"] == logs["python"]
