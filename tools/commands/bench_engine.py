"""``adcs bench --what engine``: the 5 ms path's cost per tick on each engine, measured in one run.

For ``[engine] kind`` python (the reference) and c (docs/tick-engine.md), one after the other in
this process: the wheel-step scenario (the wheel slice on its test stand) and the default mission
(flight software and plant, no bus log), the Python firmware on the python engine and the C
firmware on the c engine (the whole path each way), each as wall microseconds per 5 ms tick and
real-time factor, and the ratio python / c of each (the machine-independent figure: both ran under
the same load). Then, where valgrind is installed, the instructions per tick of the same runs
counted by callgrind (bus/instructions.py: only the run loop, not imports or set-up), which do
not swing with the machine's load.
"""
from __future__ import annotations

from bus.contract import TICK_S
from tools import scenario
from tools.scenario import ENGINES       # [engine] kind: python, c


def wheel_system(kind: str, seconds: float):
    """The wheel-step slice on ``kind``, built and not yet run: the pure-Python path (Python
    firmware) or the C path (the C firmware, on the tick engine)."""
    from tools.composition.wheel_engine import wheel_system
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": seconds}, "engine": {"kind": kind},
                                       "wheel": {"firmware": kind}})
    return wheel_system(scn, record_truth=False)


def mission_system(kind: str, seconds: float):
    """The default mission (no bus log) on ``kind``, built and not yet run, with the firmware of
    the same kind (as the wheel-step)."""
    from bus.catalogue import default_catalogue
    from tools.composition.flight_system import build_flight
    from tools.composition.mission_engine import mission_system as build
    scn = scenario.load("mission", {"scenario": {"duration_s": seconds}, "engine": {"kind": kind},
                                    "wheel": {"firmware": kind}})
    nodes, _app = build_flight(default_catalogue(), scn)
    return build(scn, None, None, None, nodes)


BUILDERS = {"wheel_step": wheel_system, "mission": mission_system}


def _timed(which: str, kind: str, seconds: float) -> dict:
    system = BUILDERS[which](kind, seconds)
    system.run()
    ticks = round(seconds / TICK_S)
    return {"simulated_s": seconds, "wall_s": round(system.wall_s, 3),
            "us_per_tick": round(system.wall_s / ticks * 1e6, 2),
            "real_time_factor": round(seconds / system.wall_s, 1)}


def _instructions_per_tick(which: str, kind: str, seconds: float) -> int:
    from bus.instructions import count
    code = (f"from bus.instructions import measured\nfrom tools.commands.bench_engine import BUILDERS\n"
            f"system = BUILDERS[{which!r}]({kind!r}, {seconds!r})\nmeasured(system.run)\n")
    return round(count(code) / round(seconds / TICK_S))


def engine_bench(wheel_seconds: float = 20.0, mission_seconds: float = 60.0,
                 instruction_seconds: float = 5.0) -> dict:
    """Wall cost per tick and real-time factor of each engine (and instructions where valgrind is)."""
    from bus import instructions
    out: dict = {}
    for which, seconds in (("wheel_step", wheel_seconds), ("mission", mission_seconds)):
        runs = {kind: _timed(which, kind, seconds) for kind in ENGINES}
        runs["python_over_c_wall"] = round(runs["python"]["wall_s"] / runs["c"]["wall_s"], 2)
        out[which] = runs
    reason = instructions.available()
    if reason is not None:
        out["instructions"] = reason
        return out
    for which in BUILDERS:
        per_tick = {kind: _instructions_per_tick(which, kind, instruction_seconds) for kind in ENGINES}
        out[which]["instructions_per_tick"] = {**per_tick, "simulated_s": instruction_seconds,
                                              "python_over_c": round(per_tick["python"] / per_tick["c"], 2)}
    return out


def print_engine(result: dict) -> None:
    for which, label in (("wheel_step", "wheel-step"), ("mission", "default mission")):
        r = result[which]
        for kind in ENGINES:
            print(f"{label} engine {kind:>6}: {r[kind]['us_per_tick']} us per 5 ms tick, "
                  f"{r[kind]['real_time_factor']}x real time ({r[kind]['simulated_s']} s)")
        print(f"{label}: python / c wall = {r['python_over_c_wall']}")
        ipt = r.get("instructions_per_tick")
        if ipt:
            print(f"{label}: {ipt['python']} instructions per tick on python, {ipt['c']} on c "
                  f"(python / c = {ipt['python_over_c']}; callgrind, first {ipt['simulated_s']} s)")
    if isinstance(result.get("instructions"), str):
        print(f"instructions per tick not counted: {result['instructions']}")
