"""The Python entry to a run, for scripts and notebooks; `adcs sim` is a thin layer on it.

    from tools import api
    r = api.run("mission", duration=300, seed=2, overrides={"adcs.CTRL_WN": 0.12})
    r.summary["detumble_time_s"]          # summary.json as a dict
    r.telemetry                           # pandas DataFrame: telemetry.csv, one row per ADCS cycle
    r.truth                               # pandas DataFrame: truth.csv

``run`` returns a :class:`Run` with the tables read into pandas; ``simulate`` does the same run,
writes the output folder and returns the summary alone (no pandas: what the command line needs).
A worked example is in docs/api.md (tests/test_docs.py executes it).

Overrides change scenario parameters before the run, checked like the scenario file: either
``{"section.key": value}`` (the form of ``adcs seeds --set``; ``window.N.key`` for the N-th
[[window]], from 1) or ``{"section": {"key": value}}``. Same scenario, seed and overrides: the same
bus log bit for bit, whichever entry ran it.

What each kind of scenario leaves in its tables:
    mission      telemetry: telemetry.csv (each 1 Hz ADCS cycle: mode, estimate, wheels, coils, errors);
                 truth: truth.csv (each 20 Hz dynamics step inside the pass windows: true and reference
                 attitude and rate, the flight's estimate; columns in tools/composition/mission_run.py)
    plant        telemetry: every sensor frame decoded from the bus (column ``frame`` names it);
                 truth: truth.csv (field and sun vector in body axes at each dynamics step)
    wheel-step   telemetry: empty; truth: truth.csv (each tick's rotor speeds, rpm)
"""
from __future__ import annotations

import contextlib
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from bus.contract import TICK_S
from tools import scenario as scenario_mod
from tools.analysis import outdir, progress as progress_mod

#: Speed factors (simulated s per wall s) a run of each kind reaches on one free core of the
#: 2-core development machine, for the announcement's time estimate only (docs/performance.md).
TYPICAL_SPEED = {"mission": 40.0, "plant": 60.0, "wheel-step": 90.0}
#: Set-up before the first tick (imports, the plant's orbit and field tables), s, same machine.
TYPICAL_SETUP_S = {"mission": 8.0, "plant": 6.0, "wheel-step": 3.0}
LinkSpec = tuple[str, bytes]


@dataclass
class Run:
    """A finished run: ``summary`` (summary.json), ``telemetry`` and ``truth`` (pandas DataFrames),
    ``out`` (the output folder, None when it was temporary and is gone), ``wall_s`` (the run loop)
    and ``setup_s`` (everything else: loading, building, writing the outputs)."""
    summary: dict[str, Any]
    telemetry: Any
    truth: Any
    out: Path | None
    wall_s: float
    setup_s: float
    files: list[str] = field(default_factory=list)


def scenario_overrides(overrides: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """``{"section.key": v}`` and ``{"section": {"key": v}}`` into tools.scenario.load's form."""
    out: dict[str, dict[str, Any]] = {}
    for key, value in (overrides or {}).items():
        if isinstance(value, Mapping):
            out.setdefault(str(key), {}).update(value)
            continue
        section, dot, name = str(key).rpartition(".")
        if not (dot and section and name):
            raise ValueError(f"override {key!r}: expected 'section.key' (e.g. 'adcs.CTRL_FAST') or "
                             "{'section': {'key': value}}")
        out.setdefault(section, {})[name] = value
    return out


def load(scenario: str | Path = "mission", *, duration: float | None = None, seed: int | None = None,
         overrides: Mapping[str, Any] | None = None,
         firmware: str | None = None, engine: str | None = None) -> scenario_mod.Scenario:
    """The checked scenario with the run's changes applied (ValueError naming a bad one)."""
    changes = scenario_overrides(overrides)
    if seed is not None:
        changes.setdefault("scenario", {})["seed"] = seed
    if duration is not None:
        changes.setdefault("scenario", {})["duration_s"] = duration
    if firmware is not None:
        changes.setdefault("wheel", {})["firmware"] = firmware
    if engine is not None:
        changes.setdefault("engine", {})["kind"] = engine
    return scenario_mod.load(str(scenario), changes)


def announcement(scn: scenario_mod.Scenario, out: Path, realtime: bool = False, speed: float = 1.0) -> str:
    """The first line of a run: what runs, for how long, where the results go, how long it should take."""
    kind = scn["scenario"]["kind"]
    sim_s = scn.n_ticks * TICK_S
    if realtime:
        pace, wall = f"real time x{speed:g}", sim_s / speed
    else:
        pace, wall = "lockstep", TYPICAL_SETUP_S.get(kind, 5.0) + sim_s / TYPICAL_SPEED.get(kind, 40.0)
    named = scn.name if scn.name == kind else f"{scn.name} ({kind})"
    return (f"adcs sim: {named}, seed {scn['scenario']['seed']}, {sim_s:g} s simulated, {pace}; "
            f"results in {out}/; expect about {_duration_text(wall)} here"
            + ("" if realtime else f" (about {TYPICAL_SPEED.get(kind, 40.0):g}x real time on a free core; "
                                   "a loaded machine is slower: the progress line shows the actual speed)"))


def _duration_text(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 600 else f"{seconds / 60:.0f} min"


def simulate(scenario: str | Path | scenario_mod.Scenario = "mission", *, out: str | Path | None = None,
             duration: float | None = None, seed: int | None = None, overrides: Mapping[str, Any] | None = None,
             firmware: str | None = None, engine: str | None = None, bus_log: str = "gz",
             interface: str | None = None, channel: str | None = None, realtime: bool = False, speed: float = 1.0, busy_wait: bool = False,
             mavlink: LinkSpec | Callable[[Path], LinkSpec] | None = None, progress: bool | Any = False,
             announce: IO[str] | None = None) -> dict[str, Any]:
    """Run a scenario into ``out`` (default out/<scenario>-<time>) and return its summary, with
    ``out``, ``wall_s`` (the run loop) and ``setup_s`` added (summary.json has neither).

    ``bus_log``: gz, text or none (bus/buslog.py). ``realtime``: SYNC paced by the wall clock at
    ``speed``, else lockstep. ``mavlink``: (endpoint, signing key), or a function of the output
    folder returning them, to expose the ground link (kind mission). ``progress``: True for the
    progress display on stderr, or a tools.analysis.progress.Progress. ``announce``: a stream that
    gets the announcement line before anything heavy is built."""
    t0 = time.perf_counter()
    scn = scenario if isinstance(scenario, scenario_mod.Scenario) else load(
        scenario, duration=duration, seed=seed, overrides=overrides, firmware=firmware, engine=engine)
    kind = scn["scenario"]["kind"]
    if mavlink is not None and kind != "mission":
        raise ValueError(f"--mavlink: scenario {scn.name} is of kind {kind}, which has no flight software "
                         "link; expected a scenario of kind mission")
    if speed != 1.0 and not realtime:
        raise ValueError(f"--speed {speed:g}: has no effect without --realtime (lockstep runs as fast "
                         "as it can); expected --realtime --speed F")
    out = Path(out) if out is not None else Path("out") / f"{scn.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    with outdir.claim(out):
        if announce is not None:
            print(announcement(scn, out, realtime, speed), file=announce, flush=True)
        bar = progress if isinstance(progress, progress_mod.Progress) else (
            progress_mod.bar(f"adcs sim {scn.name}") if progress else None)
        link = mavlink(out) if callable(mavlink) else mavlink
        try:
            summary = _execute(scn, out, interface, channel, bar, realtime, speed, busy_wait, bus_log, link)
        except BaseException:
            if bar is not None:
                bar.close(complete=False)
            raise
        wall = summary.pop("wall_s")
        if bar is not None:
            bar.close(complete=True, wall_s=wall)
        write_summary(out, summary)
    return {**summary, "out": str(out), "wall_s": round(wall, 3),
            "setup_s": round(time.perf_counter() - t0 - wall, 3)}


def write_summary(out: Path, summary: Mapping[str, Any]) -> None:
    """summary.json as `adcs sim` writes it."""
    import json
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


def _execute(scn: scenario_mod.Scenario, out: Path, interface: str | None, channel: str | None, bar,
             realtime: bool, speed: float, busy_wait: bool, bus_log: str, link: LinkSpec | None) -> dict:
    """The run of one kind (the heavy modules are imported here, after the announcement)."""
    kind = scn["scenario"]["kind"]
    if kind in ("plant", "mission"):
        from tools.composition import mission_run, sensors_run
        runner = sensors_run if kind == "plant" else mission_run
        options: dict[str, Any] = {"realtime": realtime, "speed": speed, "busy_wait": busy_wait, "bus_log": bus_log}
        if link is not None:
            options["mavlink"] = link
        return runner.run(scn, out, interface, channel, bar, **options)
    return _wheel_step(scn, out, interface, channel, bar, realtime, speed, busy_wait, bus_log)


def _wheel_step(scn, out: Path, interface, channel, bar, realtime, speed, busy_wait, bus_log) -> dict:
    """The wheel slice: open- and closed-loop steps, wheel_steps.png, truth.csv (rotor speeds per tick)."""
    import numpy as np

    from bus import buslog
    from bus.receiver import total_rejects
    from tools.analysis import plots
    from tools.analysis.wheel_analysis import RAD_S_TO_RPM, analyse
    from tools.composition.wheel_engine import wheel_system
    from tools.composition.wheel_firmware import board_report
    system = wheel_system(scn, interface, channel, log_path=buslog.log_path(out, bus_log), realtime=realtime)
    data = system.run(realtime=realtime, speed=speed, progress=bar, busy_wait=busy_wait)
    a = scn["analysis"]
    open_loop, closed_loop = analyse(scn.timeline, data.speed_rad_s,
                                     a["steady_window_s"], a["settle_band_rpm"])
    sim_s = scn.n_ticks * TICK_S
    axes = sorted(data.speed_rad_s)
    n = min(len(data.speed_rad_s[k]) for k in axes)
    table = np.column_stack([np.arange(n) * TICK_S] + [data.speed_rad_s[k][:n] * RAD_S_TO_RPM for k in axes])
    np.savetxt(out / "truth.csv", table, delimiter=",", fmt="%.9g", comments="",
               header=",".join(["t_s"] + [f"speed_rpm_{k.lower()}" for k in axes]))
    summary = {
        "scenario": scn.name, "seed": scn["scenario"]["seed"], "simulated_s": sim_s,
        "firmware": scn["wheel"]["firmware"], "engine": system.engine_name,
        "open_loop": open_loop, "closed_loop": closed_loop,
        "bus_load_pct": round(data.bus_load_pct, 3), "frames": data.frames,
        "frames_rejected": total_rejects(data.rejects), "real_time_factor": round(sim_s / data.wall_s, 1),
        "wall_s": data.wall_s, **board_report(getattr(system, "controllers", {}).values()),
    }
    if data.realtime is not None:
        summary["realtime"] = data.realtime
    plots.wheel_steps(out / "wheel_steps.png", open_loop, closed_loop, data.speed_rad_s)
    return summary


def tables(out: Path, kind: str) -> tuple[Any, Any]:
    """(telemetry, truth) of a finished run's folder as pandas DataFrames (module docstring)."""
    import pandas as pd

    def read(name: str):
        path = out / name
        return pd.read_csv(path) if path.is_file() and path.stat().st_size else pd.DataFrame()

    truth = read("truth.csv")
    if kind == "mission":
        return read("telemetry.csv"), truth
    if kind == "plant":
        frames = [read(p.name).assign(frame=p.stem.upper()) for p in sorted(out.glob("*_data.csv"))
                  + sorted(out.glob("str_star*.csv"))]
        frames = [f for f in frames if not f.empty]
        return (pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()), truth
    return pd.DataFrame(), truth


def run(scenario: str | Path = "mission", *, duration: float | None = None, seed: int | None = None,
        overrides: Mapping[str, Any] | None = None, out: str | Path | None = None, bus_log: str = "none",
        progress: bool = False, **options: Any) -> Run:
    """Run a scenario and return a :class:`Run` with its tables as pandas DataFrames.

    ``out``: keep the output folder there (PNG plots, CSVs, summary.json, the bus log if
    ``bus_log`` is gz or text); None: a temporary folder, removed once the tables are read.
    ``options``: the rest of :func:`simulate`'s keywords (firmware, interface, channel, realtime,
    speed, busy_wait, mavlink)."""
    scn = load(scenario, duration=duration, seed=seed, overrides=overrides, firmware=options.pop("firmware", None),
               engine=options.pop("engine", None))
    kind = scn["scenario"]["kind"]
    with contextlib.nullcontext(out) if out is not None else tempfile.TemporaryDirectory(prefix="adcs-api-") as where:
        folder = Path(where)
        summary = simulate(scn, out=folder, bus_log=bus_log, progress=progress, **options)
        telemetry, truth = tables(folder, kind)
        files = sorted(p.name for p in folder.iterdir() if p.is_file())
    wall, setup = summary.pop("wall_s"), summary.pop("setup_s")
    summary.pop("out")
    return Run(summary, telemetry, truth, folder if out is not None else None, wall, setup, files)

