"""`adcs fuzz`: a small budget over every target finds nothing, and the harness does find a planted bug."""
import json

from tools.commands import fuzz_cmd
from tools.commands.cli import main


def test_a_small_budget_over_every_target_finds_no_crash(capsys):
    assert main(["fuzz", "--budget", "5000", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["inputs"] == 5000 and report["crashes"] == 0
    assert set(report["targets"]) == set(fuzz_cmd.SHARES)
    assert all(t["inputs"] >= 1 for t in report["targets"].values())


def test_the_budget_is_shared_exactly():
    plan = fuzz_cmd.split_budget(1_000_000, list(fuzz_cmd.SHARES))
    assert sum(plan.values()) == 1_000_000 and min(plan.values()) >= 1000


def test_a_permissive_hub_parser_is_caught(monkeypatch):
    def old_parser(body):                   # the hub before issue 13: int(x, 16) accepts '-01', '0x1', 'FFF'
        try:
            dlc = int(body[2], 16)
            int(body[1], 16)
            payload = bytes(int(b, 16) for b in body[3:])
        except (ValueError, IndexError):
            return None
        if len(body[1]) not in (3, 8) or dlc != len(payload) or dlc > 8:
            return None
        return f"{body[1].upper()} ".encode(), payload.hex().encode()
    monkeypatch.setattr("bus.socketcand_hub._parse_send", old_parser)
    report = fuzz_cmd.fuzz(3000, only=["hub_parser"])
    assert report["crashes"] > 0 and "reference disagrees" in report["crash_inputs"][0]["error"]


def test_a_loader_that_raises_something_else_is_a_crash(monkeypatch, tmp_path):
    from tools import scenario
    real = scenario.load

    def fragile(name, overrides=None):
        real(name, overrides)                # a file that loads, then trips the planted bug
        raise TypeError("planted")
    monkeypatch.setattr(scenario, "load", fragile)
    out = tmp_path / "crashes.json"
    assert main(["fuzz", "--budget", "300", "--only", "scenario", "--out", str(out)]) == 1
    crashes = json.loads(out.read_text())
    assert crashes and crashes[0]["error"] == "TypeError: planted" and crashes[0]["input"]


def test_a_target_that_stops_counts_the_inputs_it_ran_not_its_plan(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("planted: no link")
    monkeypatch.setattr("flightsw.tmtc.link.MavlinkLink.__init__", broken)
    report = fuzz_cmd.fuzz(2000, only=["mavlink", "key_files"])
    link = report["targets"]["mavlink"]
    assert link["inputs"] == 0 and link["planned"] > 0 and link["crashes"] == 1
    assert report["inputs"] == report["targets"]["key_files"]["inputs"] == report["targets"]["key_files"]["planned"]


def test_a_link_that_fails_inside_its_parser_is_a_crash(monkeypatch):
    def fragile(self, m, addr):
        raise KeyError("planted")
    monkeypatch.setattr("flightsw.tmtc.link.MavlinkLink._dispatch", fragile)
    report = fuzz_cmd.fuzz(300, only=["mavlink"])
    assert report["crashes"] > 0 and "parser_error" in report["crash_inputs"][0]["error"]


def test_a_resume_that_lets_csv_s_error_out_is_a_crash(monkeypatch):
    import csv

    def fragile(self, seed_of):                 # resume before issue 26.7: csv's own error escaped
        raise csv.Error("field larger than field limit (131072)")
    monkeypatch.setattr("tools.campaigns.store.Journal._recover", fragile)
    report = fuzz_cmd.fuzz(20, only=["runs_csv"])
    assert report["crashes"] == 20 and report["crash_inputs"][0]["error"].startswith("Error: field larger")


def test_the_same_seed_gives_the_same_mavlink_datagrams(monkeypatch):
    """Signed packets carry a fixed signing timestamp, not the wall clock: a seed replays exactly."""
    import hashlib
    import time

    from tools.fuzz.harness import Harness
    seen = []
    run = Harness.guarded

    def record(self, target, data, action, allowed=(), inputs=1):
        seen[-1].update(repr(data).encode())
        return run(self, target, data, action, allowed, inputs)

    monkeypatch.setattr(Harness, "guarded", record)
    for shift_s in (0.0, 7.0):                     # the second run's wall clock moves on
        monkeypatch.setattr(time, "time", lambda shift_s=shift_s, now=time.time: now() + shift_s)
        seen.append(hashlib.sha256())
        assert fuzz_cmd.fuzz(200, seed=5, only=["mavlink"])["crashes"] == 0
    assert seen[0].digest() == seen[1].digest()
