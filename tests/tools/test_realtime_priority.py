"""`--priority N` (tools/realtime_priority.py): SCHED_FIFO and locked memory where the OS permits
them, a one-line note where it does not, never a failure; bad values refused with exit 2."""
from __future__ import annotations

import argparse
import os

import pytest

from tools import realtime_priority
from tools.commands.cli import main

WHEEL = ["sim", "--scenario", "wheel-step", "--duration", "0.1"]


@pytest.mark.parametrize("text, expected", [("0", "expected a SCHED_FIFO priority 1..99"),
                                            ("100", "expected a SCHED_FIFO priority 1..99"),
                                            ("high", "'high' is not an integer")])
def test_a_priority_outside_the_fifo_range_is_refused(text, expected):
    with pytest.raises(argparse.ArgumentTypeError, match=expected):
        realtime_priority.priority_number(text)


@pytest.mark.parametrize("argv, expected", [
    ([*WHEEL, "--priority", "80"], "--priority 80: has no effect without --realtime"),
    ([*WHEEL, "--realtime", "--priority", "0"], "--priority: 0: expected a SCHED_FIFO priority 1..99"),
    (["bench", "--what", "wheel", "--priority", "5"], "only --what realtime and --what two-process use it"),
])
def test_bad_priority_arguments_are_one_line_and_exit_2(argv, expected, tmp_path, capsys):
    try:
        code = main([*argv, "--out", str(tmp_path / "o")] if argv[0] == "sim" else argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert expected in err.strip().splitlines()[-1], err


def test_a_refused_scheduler_and_memory_lock_are_notes_not_failures(monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    monkeypatch.setattr(realtime_priority, "_has_capability", lambda bit: False)
    monkeypatch.setattr(realtime_priority.resource, "getrlimit", lambda which: (65536, 65536))
    notes = realtime_priority.apply(80)
    assert len(notes) == 2
    assert "SCHED_FIFO not permitted (EPERM" in notes[0] and "normal priority" in notes[0]
    assert "memory not locked" in notes[1] and "65536 bytes" in notes[1]


def test_the_notes_go_to_stderr_one_line_each_and_the_run_goes_on(monkeypatch, capsys):
    monkeypatch.setattr(realtime_priority, "apply", lambda p: ["--priority 7: SCHED_FIFO not permitted"])
    monkeypatch.setattr(realtime_priority, "rt_throttled", lambda: True)
    monkeypatch.setattr(os, "sched_getscheduler", lambda pid: os.SCHED_FIFO)
    args = argparse.Namespace(priority=7, realtime=True, busy_wait=True)
    realtime_priority.apply_from_args(args, "adcs sim")
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "adcs sim: --priority 7: SCHED_FIFO not permitted"
    assert lines[1].startswith("adcs sim: --busy-wait under SCHED_FIFO") and len(lines) == 2


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="no SCHED_FIFO on this OS")
def test_where_permitted_the_process_runs_under_sched_fifo():
    """In a child process (so the test runner keeps its own policy)."""
    import multiprocessing
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        policy, priority, notes = pool.apply(_child_apply, (3,))
    if any("SCHED_FIFO not permitted" in n for n in notes):
        assert policy == os.SCHED_OTHER                       # refused: said so, and nothing changed
    else:
        assert (policy, priority) == (os.SCHED_FIFO, 3)


def _child_apply(priority: int):
    notes = realtime_priority.apply(priority)
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, notes


def test_across_processes_the_priority_also_serves_lockstep(monkeypatch):
    """`adcs fsw`/`adcs plant`/`adcs bus hub` take --priority without --realtime: in lockstep each tick
    waits for the other processes' wake-ups."""
    from tools.commands.cli import build_parser
    applied = []
    monkeypatch.setattr(realtime_priority, "apply", lambda p: applied.append(p) or [])
    from tools.commands.process_cmd import _scenario
    for side in ("plant", "fsw"):
        args = build_parser().parse_args([side, "--duration", "0.1", "--priority", "5"])
        _scenario(args)
    assert applied == [5, 5]
