"""Campaign inputs at their limits: one line naming the file and field, exit 2, nothing allocated or
run first; a campaign folder that is someone else's refused; resume says what it dropped."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tools.campaigns import campaign, store
from tools.commands.cli import main


def _one_line_error(capsys, argv: list[str], *needles: str) -> str:
    """Exit 2 and one error line (argparse's refusals: its usage, then the one line)."""
    if argv[-1] == "argparse":
        with pytest.raises(SystemExit) as exc:
            main(argv[:-1])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()[-1:]
    else:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    for n in needles:
        assert n in err[0], err[0]
    return err[0]


def _file(tmp_path: Path, text: str) -> str:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("text, needles", [
    ("[campaign]\nruns = 9223372036854775807\n", ["c.toml", "[campaign].runs", f"1 .. {campaign.MAX_RUNS}"]),
    ('[dispersions]\n"magnetometer.bias_sbc_nt" = { dist = "uniform", low = -1.7e308, high = 1.7e308 }\n',
     ["c.toml", "magnetometer.bias_sbc_nt", "reaches 1.7e+308", "1e+12"]),
    ('[dispersions]\n"magnetometer.bias_sbc_nt" = { dist = "normal", sigma = 1e300 }\n',
     ["magnetometer.bias_sbc_nt", "reaches 3e+300"]),
    ('[dispersions]\n"world.start_utc" = { dist = "uniform", low = -1e12, high = 1e12 }\n',
     ["world.start_utc", "outside the calendar"]),
    ('[dispersions]\n"world.start_utc" = { dist = "uniform", low = 0.0, high = 2.5e11 }\n',
     ["world.start_utc = 250000000000.0", "[world]", "IGRF"]),
])
def test_a_campaign_file_beyond_its_limits_is_one_line_naming_file_and_field(tmp_path, capsys, text, needles):
    out = tmp_path / "out"
    _one_line_error(capsys, ["montecarlo", "--campaign", _file(tmp_path, text), "--runs", "1", "--out", str(out)],
                    *needles)
    assert not out.exists()                       # refused before any folder, list or run


@pytest.mark.parametrize("argv, needle", [
    (["montecarlo", "--runs", "100000000", "--out", "{out}"], "--runs 100000000: expected 1 .. 10000"),
    (["montecarlo", "--only", "0-99999999999", "--out", "{out}", "argparse"], "more than 10000 runs"),
    (["seeds", "--seeds", "0-99999999999", "--out", "{out}", "argparse"], "more than 10000 runs"),
])
def test_run_counts_beyond_the_limit_are_refused_before_any_list_is_made(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    _one_line_error(capsys, [a.replace("{out}", str(out)) for a in argv], needle)
    assert not out.exists()


def test_run_lists_parse_and_count():
    from tools.commands.montecarlo_cmd import run_list
    assert run_list("3,1,2-4") == [1, 2, 3, 4] and run_list("0-9999") == list(range(10_000))


def test_an_existing_folder_that_is_not_a_campaign_s_is_left_alone(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my notes\n")
    (out / "summaries.jsonl").write_text('{"mine": 1}\n')
    _one_line_error(capsys, ["montecarlo", "--runs", "1", "--duration", "1", "--out", str(out)],
                    "not a campaign's folder", "report.md")
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "summaries.jsonl"]
    assert (out / "report.md").read_text() == "my notes\n"


COLUMNS = [*store.FIXED, "m"]


def _journal(out: Path, rows: list[list[str]], seed_of=lambda k: 100 + k) -> store.Journal:
    out.mkdir()
    j = store.Journal(out, COLUMNS, json.dumps({"c": 1}), resume=False)
    j.close()
    with open(out / "runs.csv", "a", newline="") as f:
        csv.writer(f).writerows(rows)
    return store.Journal(out, COLUMNS, json.dumps({"c": 1}), resume=True, seed_of=seed_of)


def test_resume_drops_disagreeing_duplicates_and_garbled_rows_and_says_so(tmp_path):
    j = _journal(tmp_path / "c", [
        ["0", "100", "ok", "", "1.0", "NOMINAL", "5"],
        ["1", "101", "ok", "", "1.0", "NOMINAL", "6"], ["1", "101", "ok", "", "2.0", "NOMINAL", "6"],   # same result
        ["2", "102", "ok", "", "1.0", "NOMINAL", "7"], ["2", "102", "ok", "", "1.0", "NOMINAL", "700"],  # disagree
        ["3", "999", "ok", "", "1.0", "NOMINAL", "8"],                     # not run 3's seed
        ["x4", "104", "ok"],                                              # torn in the middle
        ["\u00b2", "102", "ok", "", "1.0", "NOMINAL", "7"],              # a digit int() does not read
    ])
    j.close()
    assert sorted(j.done) == [0, 1]
    said = " | ".join(j.dropped)
    assert "run 1: 1 duplicate row(s) of the same result" in said
    assert "run 2: 2 rows that disagree: all dropped, re-run" in said
    assert "3 garbled row(s)" in said and "line(s) 7, 8, 9" in said
    assert [r[0] for r in csv.reader(open(tmp_path / "c" / "runs.csv"))] == ["run", "0", "1"]


def test_resume_on_a_field_beyond_csv_s_limit_is_one_line_naming_the_file(tmp_path):
    with pytest.raises(ValueError) as exc:
        _journal(tmp_path / "c", [["0", "100", "ok", "x" * (200 * 1024), "1.0", "NOMINAL", "5"]])
    text = str(exc.value)
    assert "runs.csv line" in text and "131072" in text and "\n" not in text


@pytest.mark.parametrize("start, needle", [("9999-06-01T00:00:00Z", "year 10000 is out of range"),
                                           ("1950-06-01T00:00:00Z", "tai_minus_utc_s")])
def test_a_start_the_world_cannot_hold_is_one_world_line_and_leaves_no_bus_open(tmp_path, start, needle):
    import subprocess
    import sys
    from tools import scenario
    text = (scenario.SCENARIO_DIR / "mission.toml").read_text().replace("[world]\n", f'[world]\nstart_utc = "{start}"\n', 1)
    path = tmp_path / "late.toml"
    path.write_text(text)
    run = subprocess.run([sys.executable, "-m", "tools.commands.cli", "sim", "--scenario", str(path), "--duration", "2",
                          "--bus-log", "none", "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).resolve().parents[2])
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()         # the run's announcement (what it runs), then one error line
    assert lines[0].startswith("adcs sim: mission, seed 1, 2 s simulated") and len(lines) == 2
    assert lines[1] == f"adcs sim: error: late.toml [world]: {run.stderr.split('[world]: ')[1].strip()}"
    assert needle in run.stderr and "LockstepBus" not in run.stderr
