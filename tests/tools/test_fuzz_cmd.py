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
    assert sum(plan.values()) == 1_000_000 and min(plan.values()) >= 5000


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
