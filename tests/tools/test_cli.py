"""The adcs command as a user runs it."""
import gzip
import json

import pytest

from tools.commands.cli import SUBCOMMANDS, build_parser, main


@pytest.fixture(scope="module")
def sim_out(run_sim):
    return run_sim("wheel-step", 30)


def test_help_on_every_level(capsys):
    for argv in (["--help"], *([name, "--help"] for name in SUBCOMMANDS), ["bus", "decode", "--help"]):
        with pytest.raises(SystemExit) as exc:
            build_parser().parse_args(argv)
        assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_sim_writes_summary_log_and_plot(sim_out):
    summary = json.loads((sim_out / "summary.json").read_text())
    assert {"open_loop", "closed_loop", "bus_load_pct", "frames_rejected", "real_time_factor"} <= set(summary)
    assert {"duty", "time_constant_s", "steady_speed_rpm"} <= set(summary["open_loop"][0])
    assert (sim_out / "bus.log.gz").stat().st_size > 0 and not (sim_out / "bus.log").exists()
    assert (sim_out / "wheel_steps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bus_decode_names_frames_and_signals(sim_out, capsys):
    assert main(["bus", "decode", str(sim_out / "bus.log.gz"), "--limit", "40", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 40
    sync = next(r for r in rows if r["name"] == "SYNC")
    enc = next(r for r in rows if r["name"] == "RW_ENC_X")
    assert sync["signals"]["TICK"] == 0 and 0 <= enc["signals"]["ANGLE"] < 360


def test_bus_stats_counts_rates_and_rejects(sim_out, capsys):
    assert main(["bus", "stats", str(sim_out / "bus.log.gz"), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["per_frame"]["RW_ENC_X"]["rate_hz"] == pytest.approx(200, rel=0.01)
    assert stats["per_frame"]["RW_TLM_Y"]["rate_hz"] == pytest.approx(10, rel=0.02)
    assert stats["rejected"] == {} and stats["bus_load_pct"] > 0


def test_bus_stats_sees_a_corrupted_log(sim_out, tmp_path, capsys):
    lines = gzip.decompress((sim_out / "bus.log.gz").read_bytes()).decode().splitlines()[:200]
    lines[50] = lines[50].replace("#", "#FF", 1)               # a frame with two extra bytes
    bad = tmp_path / "bad.log"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["bus", "stats", str(bad), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rejected"].get("wrong_length") == 1


@pytest.mark.parametrize("kind,name", [("text", "bus.log"), ("none", None)])
def test_bus_log_kinds(tmp_path, kind, name):
    out = tmp_path / kind
    assert main(["sim", "--scenario", "wheel-step", "--duration", "2", "--bus-log", kind, "--out", str(out)]) == 0
    logs = sorted(p.name for p in out.glob("bus.log*"))
    assert logs == ([name] if name else [])
    if name:                            # the run's channel ([bus] channel of wheel-step: adcs), not can0
        assert (out / name).read_text().startswith("(0.000105) adcs 080#")
    assert not (out / ".adcs.lock").exists()          # a clean exit leaves only results


def test_missing_files_and_bad_scenarios_are_clear_errors(tmp_path, capsys):
    assert main(["bus", "stats", str(tmp_path / "none.log")]) == 2
    assert "bus log not found" in capsys.readouterr().err
    assert main(["sim", "--scenario", "no-such-scenario", "--out", str(tmp_path)]) == 2
    assert "no scenario named 'no-such-scenario'" in capsys.readouterr().err
