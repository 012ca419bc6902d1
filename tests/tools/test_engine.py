"""tools/composition/engine.py: [engine] kind resolved against what builds here."""
from __future__ import annotations

import pytest

from tools.composition import engine
from tools import scenario
from tools.composition.engine import engine_kind


def test_the_default_is_c_where_it_builds(monkeypatch, capsys):
    monkeypatch.setattr(engine, "_unavailable", lambda: None)
    scn = scenario.load("wheel-step")
    assert scn["engine"]["kind"] == "" and engine_kind(scn) == "c" == scn["engine"]["kind"]
    assert capsys.readouterr().err == ""


def test_without_a_compiler_the_default_runs_python_with_a_note(monkeypatch, capsys):
    monkeypatch.setattr(engine, "_unavailable", lambda: "no C compiler found")
    assert engine_kind(scenario.load("wheel-step")) == "python"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no C compiler found" in err and "pure-Python" in err
    with pytest.raises(ValueError, match='kind = "c".*no C compiler found.*kind = "python"'):
        engine_kind(scenario.load("wheel-step", {"engine": {"kind": "c"}}))


def test_python_needs_nothing_and_a_wrong_kind_is_bad_input(monkeypatch):
    monkeypatch.setattr(engine, "_unavailable", lambda: pytest.fail("python must not build the C twins"))
    assert engine_kind(scenario.load("wheel-step", {"engine": {"kind": "python"}})) == "python"
    with pytest.raises(ValueError, match=r"\[engine\].kind: 'rust', expected one of python, c"):
        scenario.load("wheel-step", {"engine": {"kind": "rust"}})
