"""`adcs bench --what engine`: both engines measured in one run, each figure printed."""
from __future__ import annotations

from bus import instructions
from tools.commands.bench_engine import engine_bench, print_engine


def test_both_engines_on_both_scenarios_and_the_reason_without_valgrind(monkeypatch, capsys):
    monkeypatch.setattr(instructions, "available", lambda: "valgrind not found (apt-get install valgrind)")
    result = engine_bench(wheel_seconds=0.5, mission_seconds=0.5)
    for which in ("wheel_step", "mission"):
        r = result[which]
        assert r["python"]["us_per_tick"] > 0 and r["c"]["us_per_tick"] > 0
        assert r["python_over_c_wall"] == round(r["python"]["wall_s"] / r["c"]["wall_s"], 2)
    print_engine(result)
    out = capsys.readouterr().out
    assert out.count("us per 5 ms tick") == 4 and "not counted: valgrind not found" in out
