"""`adcs faults`: a fault campaign against the mission, and what the flight software made of each.

Each fault runs the default mission scenario once, whole (tumbling start, detumbling, sun tracking,
the imaging and target passes), beside one fault-free run; ``--quick`` runs instead the quiet start
(nominal attitude, short flight timeouts, no passes, 120 s) with the timed faults no later than
``QUICK_AT_S``. Runs are independent and go ``--jobs`` at a time; each is deterministic.

    bus      frames of the named ids dropped / corrupted / duplicated / delayed / reordered with a
             probability (bus/fault_injector.py on every host's transmissions), from the start
    babble   a node floods an unknown high-priority identifier, ``per_tick`` frames every 5 ms
    silence  a node stops at ``at_s`` (plant devices: MAG, CSS, FSS, STR, MTQ, RW_X...; flight
             nodes: RWC_X, RWC_Y, RWC_Z)
    sensor   a sensor's output fails at ``at_s``: ``mode`` stuck or nan (plant/devices/sensor_fault.py)
    device   scenario overrides from the start ({section: {key: value}}: a magnetometer bias or
             noise, an open torquer coil, raised wheel friction, a seized wheel, ...)

``detected`` is yes when an FDIR event of warning severity or worse was raised, frames were
rejected by the receivers' checks, or a driver refused samples (incomplete star-tracker samples,
absurd magnetometer values); ``time_to_detect_s`` counts from the fault's start (empty when only a
driver counter shows it); ``response`` is the events raised and the final mode (and, for a fault
the campaign expects to pass unseen, its ``why_not``). Beside them, the run's mission figures
(mission_run.py): detumble time, pointing error and stability (p95) in each pass, sun tracking
and knowledge error. Writes DIR/faults.csv and DIR/faults.md, the fault-free run in the first row,
and each run's own results in DIR/runs/.
"""
from __future__ import annotations

import argparse
import csv
import functools
import json
import sys
import tomllib
from pathlib import Path

from bus.babbler import Babbler
from bus.catalogue import default_catalogue
from bus.fault_injector import KINDS, FaultRule
from bus.receiver import total_rejects
from plant.devices.sensor_fault import SensorFaultParams
from tools import scenario
from tools.composition import mission_run
from tools.campaigns.progress import CampaignProgress
from tools.composition.plant_system import SENSOR_FRAMES

SENSOR_SECTIONS = tuple(SENSOR_FRAMES)

QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]},
         "adcs": {"DETUMBLE_HOLD_S": 5.0, "STALE_S": 2.0, "HB_TIMEOUT_S": 2.0}}
FDIR_EVENTS = ("SENSOR_EXCLUDED", "SENSOR_FROZEN", "NODE_SILENT", "WHEEL_SATURATED", "WHEEL_OVER_LIMIT",
               "WHEEL_FRICTION_HIGH", "WHEEL_SEIZED", "ESTIMATOR_DIVERGED", "TORQUER_COIL_OPEN")
QUICK_AT_S = 30.0            # --quick: when the timed faults (silence, sensor) start
QUICK_DURATION_S = 120.0
AT_S = 1200.0                # default campaign: timed faults start in NOMINAL, after detumbling
ENC = ["RW_ENC_X", "RW_ENC_Y", "RW_ENC_Z"]
STR = ["STR_STAR1", "STR_STAR2", "STR_STAR3"]
DEFAULT_CAMPAIGN = [
    {"name": "encoder frames lost 5 %", "kind": "bus", "fault": "drop", "frames": ENC, "probability": 0.05},
    {"name": "magnetometer frames corrupted 5 %", "kind": "bus", "fault": "corrupt", "frames": ["MAG_DATA"],
     "probability": 0.05},
    {"name": "fine sun sensor frames duplicated 5 %", "kind": "bus", "fault": "duplicate", "frames": ["FSS_DATA"],
     "probability": 0.05},
    {"name": "star tracker frames delayed 5 %", "kind": "bus", "fault": "delay", "frames": STR, "probability": 0.05},
    {"name": "wheel telemetry reordered 5 %", "kind": "bus", "fault": "reorder",
     "frames": ["RW_TLM_X", "RW_TLM_Y", "RW_TLM_Z"], "probability": 0.05},
    {"name": "babbling node on id 0x001", "kind": "babble", "id": 1, "per_tick": 5},
    {"name": "fine sun sensor silent", "kind": "silence", "node": "FSS", "at_s": AT_S},
    {"name": "star tracker silent", "kind": "silence", "node": "STR", "at_s": AT_S},
    {"name": "magnetometer silent", "kind": "silence", "node": "MAG", "at_s": AT_S},
    {"name": "wheel controller Y silent", "kind": "silence", "node": "RWC_Y", "at_s": AT_S},
    {"name": "torquer driver silent", "kind": "silence", "node": "MTQ", "at_s": AT_S},
    {"name": "magnetometer stuck", "kind": "sensor", "sensor": "magnetometer", "mode": "stuck", "at_s": AT_S},
    {"name": "star tracker stuck (valid solution)", "kind": "sensor", "sensor": "star_tracker", "mode": "stuck",
     "at_s": 1700.0},
    {"name": "star tracker stuck (no solution)", "kind": "sensor", "sensor": "star_tracker", "mode": "stuck",
     "at_s": AT_S, "why_not": "it froze on a frame without a solution (VALID 0): that reads as a tracker that "
                              "sees no stars, which the fault-free run also is for up to 774 s in NOMINAL, "
                              "so no timeout shorter than that can call it a fault"},
    {"name": "magnetometer sending NaN", "kind": "sensor", "sensor": "magnetometer", "mode": "nan", "at_s": AT_S},
    {"name": "fine sun sensor sending NaN", "kind": "sensor", "sensor": "fss", "mode": "nan", "at_s": AT_S},
    {"name": "magnetometer biased 15 uT", "kind": "device",
     "overrides": {"magnetometer": {"bias_sbc_nt": [15000.0, -15000.0, 0.0]}}},
    {"name": "magnetometer noise x20", "kind": "device", "overrides": {"magnetometer": {"noise_sigma_nt": 10000.0}}},
    {"name": "torquer coil X open", "kind": "device", "overrides": {"torquer": {"open_coil": [True, False, False]}}},
    {"name": "wheel friction raised (2 mNm Coulomb)", "kind": "device",
     "overrides": {"wheel": {"coulomb_friction_nm": 0.002}}},
    {"name": "wheel Y seized", "kind": "device", "overrides": {"wheel": {"seized_axes": "Y"}}},
]
FAULT_KEYS = {"bus": {"name", "kind", "fault", "frames", "probability", "hold", "why_not"},
              "babble": {"name", "kind", "id", "per_tick", "why_not"},
              "silence": {"name", "kind", "node", "at_s", "why_not"},
              "sensor": {"name", "kind", "sensor", "mode", "at_s", "why_not"},
              "device": {"name", "kind", "overrides", "why_not"}}


def register(sub) -> None:
    p = sub.add_parser("faults", help="run a fault campaign against the mission", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--campaign", type=Path, default=None,
                   help=f"TOML file with [[fault]] tables (default: the built-in campaign of {len(DEFAULT_CAMPAIGN)} faults)")
    p.add_argument("--out", type=Path, default=Path("out/faults"), help="output folder (default out/faults)")
    p.add_argument("--scenario", default="mission", help="mission-kind scenario (default mission)")
    p.add_argument("--quick", action="store_true",
                   help=f"quiet start instead of the whole scenario: nominal attitude, no passes, timed faults "
                        f"by {QUICK_AT_S:g} s, {QUICK_DURATION_S:g} s per run")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds per run (default: the scenario's, 120 with --quick)")
    from tools.commands.montecarlo_cmd import add_engine_args
    add_engine_args(p)
    p.add_argument("--jobs", type=int, default=None, dest="jobs", help="the same as --workers (kept for old scripts)")
    p.add_argument("--run-timeout", type=float, default=None,
                   help="wall seconds one run may take before it counts as an error (default: max(600, duration))")
    p.set_defaults(func=run)


def _number(value, lo: float, hi: float) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and lo <= value <= hi


def _integer(value, lo: int, hi: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi


@functools.lru_cache(maxsize=8)
def node_names(scn_name: str = "mission") -> tuple[str, ...]:
    """The named nodes a silence fault can stop: the flight host's and the plant's, as built for a run."""
    from tools.composition.flight_system import build_flight
    from tools.composition.plant_system import PlantSystem
    scn = scenario.load(scn_name, {"scenario": {"duration_s": 1.0}})
    nodes, _app = build_flight(default_catalogue(), scn)
    plant = PlantSystem(scn)
    try:
        names = [getattr(n, "name", "") for n in [*nodes, *plant.plant.nodes]]
    finally:
        plant.close()
    return tuple(n for n in names if n)


def check_fault(where: str, f, scn_name: str = "mission") -> None:
    """One campaign entry: refused with a ValueError naming the entry and the field."""
    if not isinstance(f, dict) or not isinstance(f.get("kind"), str) or f["kind"] not in FAULT_KEYS:
        raise ValueError(f"{where}: kind must be one of {', '.join(FAULT_KEYS)}")
    unknown = sorted(set(f) - FAULT_KEYS[f["kind"]])
    if unknown or not isinstance(f.get("name"), str) or not f["name"]:
        raise ValueError(f"{where} ({f.get('name')!r}): unknown key(s) {unknown} or no name; "
                         f"expected {', '.join(sorted(FAULT_KEYS[f['kind']]))}")
    where = f"{where} ({f['name']})"
    if not isinstance(f.get("why_not", ""), str):
        raise ValueError(f"{where}: why_not must be a text")
    kind = f["kind"]
    if kind == "bus":
        frames = f.get("frames", [])
        if not isinstance(f.get("fault"), str) or f["fault"] not in KINDS:
            raise ValueError(f"{where}: fault must be one of {', '.join(KINDS)}")
        if not isinstance(frames, list) or not frames or not all(isinstance(n, str) for n in frames):
            raise ValueError(f"{where}: frames must be a list of frame names (bus/adcs.dbc)")
        cat = default_catalogue()
        missing = [n for n in frames if n not in cat.by_name]
        if missing:
            raise ValueError(f"{where}: no frame named {', '.join(missing)} in the catalogue")
        if not _number(f.get("probability"), 0.0, 1.0) or not _integer(f.get("hold", 8), 1, 1000):
            raise ValueError(f"{where}: probability must be 0 .. 1 and hold an integer 1 .. 1000")
    elif kind == "babble" and not (_integer(f.get("id"), 0, 0x7FF) and _integer(f.get("per_tick"), 1, 50)):
        raise ValueError(f"{where}: babble needs id 0..0x7FF and per_tick 1..50")
    elif kind == "silence":
        names = node_names(scn_name)
        if not isinstance(f.get("node"), str) or f["node"] not in names:
            raise ValueError(f"{where}: node {f.get('node')!r} is not a node of the run; expected one of "
                             f"{', '.join(names)}")
    elif kind == "sensor":
        if not isinstance(f.get("sensor"), str) or f["sensor"] not in SENSOR_SECTIONS:
            raise ValueError(f"{where}: sensor must be one of {', '.join(SENSOR_SECTIONS)}")
        if not isinstance(f.get("mode"), str):
            raise ValueError(f"{where}: mode must be a text")
        SensorFaultParams(f["mode"])
    elif kind == "device":
        over = f.get("overrides")
        if not isinstance(over, dict) or not over or not all(isinstance(v, dict) for v in over.values()):
            raise ValueError(f"{where}: overrides must be a table of sections, e.g. {{ wheel = {{ ... }} }}")
        try:
            scenario.load(scn_name, {k: dict(v) for k, v in over.items()})
        except ValueError as exc:
            raise ValueError(f"{where}: overrides: {exc}") from None
    if kind in ("silence", "sensor") and not _number(f.get("at_s", 0.0), 0.0, 1e7):
        raise ValueError(f"{where}: at_s {f.get('at_s')!r}, expected a time of 0 .. 1e7 s")


def load_campaign(path: Path | None, scn_name: str = "mission") -> list[dict]:
    """The campaign's faults, each checked (``check_fault``) before any run starts."""
    if path is None:
        faults = DEFAULT_CAMPAIGN
    else:
        if not path.is_file():
            raise FileNotFoundError(f"campaign file not found: {path}")
        try:
            faults = tomllib.loads(path.read_text(encoding="utf-8")).get("fault")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not valid TOML: {exc}") from None
        if not isinstance(faults, list) or not faults:
            raise ValueError(f"{path}: expected one or more [[fault]] tables")
    for i, f in enumerate(faults):
        check_fault(f"fault[{i}]", f, scn_name)
    return faults


def _start_s(fault: dict | None, quick: bool) -> float:
    """When the fault starts (0: from the start)."""
    if fault is None or fault["kind"] not in ("silence", "sensor"):
        return 0.0
    at = float(fault.get("at_s", 0.0))
    return min(at, QUICK_AT_S) if quick else at


def _setup(fault: dict | None, start: float, tick_s: float, seen: dict):
    """The run's fault injection and the per-tick watch of the receivers' reject counters."""
    def setup(system, app):
        injectors = []
        if fault is not None and fault["kind"] == "bus":      # on every host: whoever sends the frames
            cat = default_catalogue()
            rule = FaultRule(fault["fault"], fault["probability"], frozenset(cat[n].frame_id for n in fault["frames"]),
                             hold=fault.get("hold", 8))
            injectors = system.inject_faults([rule], seed=1)
        elif fault is not None and fault["kind"] == "babble":
            system.add_nodes("plant", [Babbler(fault["id"], fault["per_tick"])])
        seen["injected"] = lambda: sum(sum(i.injected.values()) for i in injectors)
        seen["drivers"] = lambda: {"star samples incomplete": app.d["str"].incomplete,
                                   "magnetometer samples absurd": app.d["mag"].absurd}
        silence_tick = round(start / tick_s) if fault is not None and fault["kind"] == "silence" else -1

        def hook(tick: int) -> None:
            if tick == silence_tick:
                system.silence(fault["node"])
            if "rejected_s" not in seen and tick % 20 == 0 and sum(total_rejects(system.rejects()).values()):
                seen["rejected_s"] = tick * tick_s
        return hook
    return setup


def _window_figures(windows: list[dict]) -> dict:
    out = {}
    for mode in ("IMAGING", "TARGET"):
        w = next((w for w in windows if w["mode"] == mode), {})
        out[f"{mode.lower()}_pointing_arcsec_p95"] = w.get("pointing_error_arcsec_p95")
        out[f"{mode.lower()}_stability_arcsec_s_p95"] = w.get("stability_arcsec_s_p95")
    return out


def run_one(scn_name: str, quick: bool, duration_s: float | None, fault: dict | None, out: Path) -> dict:
    """One run of the campaign (picklable arguments: it may run in a worker process)."""
    over = {k: dict(v) for k, v in QUIET.items()} if quick else {}
    for section, values in (fault or {}).get("overrides", {}).items():
        over.setdefault(section, {}).update(values)
    start = _start_s(fault, quick)
    if fault is not None and fault["kind"] == "sensor":
        over.setdefault(fault["sensor"], {}).update({"fault": fault["mode"], "fault_at_s": start})
    if duration_s is not None or quick:
        over["scenario"] = {"duration_s": duration_s or QUICK_DURATION_S}
    scn = scenario.load(scn_name, over)
    if quick:
        scn.windows.clear()
    out.mkdir(parents=True, exist_ok=True)
    seen: dict = {}
    summary = mission_run.run(scn, out, None, None, None, setup=_setup(fault, start, scn.tick_s, seen))
    (out / "summary.json").write_text(json.dumps({"fault": fault, **summary}, indent=2, default=str) + "\n")
    fdir = [e for e in summary["events"] if e["name"] in FDIR_EVENTS and e["t_s"] >= start]
    times = [e["t_s"] for e in fdir] + ([seen["rejected_s"]] if "rejected_s" in seen else [])
    detected = bool(times)
    response = sorted({e["name"] for e in fdir})
    drivers = {k: v for k, v in seen["drivers"]().items() if v}
    if drivers:
        detected = True
        response.append(", ".join(f"{k} {v}" for k, v in drivers.items()))
    if summary["frames_rejected"]:
        response.append("rejected " + ", ".join(f"{k} {v}" for k, v in sorted(summary["frames_rejected"].items())))
    if fault is not None and fault["kind"] == "bus":
        response.insert(0, f"{seen['injected']()} frames {fault['fault']}")
    final_mode = summary["mode_timeline"][-1]["mode"] if summary["mode_timeline"] else "SAFE"
    return {"fault": fault["name"] if fault else "fault-free", "detected": "yes" if detected else "no",
            "time_to_detect_s": round(min(times) - start, 2) if times else None,
            "response": "; ".join(response + [f"final mode {final_mode}"]
                                  + ([f"not detected: {fault['why_not']}"] if fault and not detected
                                     and fault.get("why_not") else [])),
            "detumble_time_s": summary["detumble_time_s"], **_window_figures(summary["windows"]),
            "sun_tracking_error_deg_p95": summary["sun_tracking_error_deg_p95"],
            "knowledge_error_arcsec_p95": summary["knowledge_error_arcsec_p95_nominal"],
            "final_mode": final_mode}


def _run_spec(spec: tuple) -> dict:
    """``run_one`` on one tuple of arguments (the engine's task)."""
    return run_one(*spec)


def _error_row(fault: dict | None, error: str) -> dict:
    """The table row of a run that raised or whose worker died: the same columns, the error as response."""
    return {"fault": fault["name"] if fault else "fault-free", "detected": "error", "time_to_detect_s": None,
            "response": error, "detumble_time_s": None, **_window_figures([]), "sun_tracking_error_deg_p95": None,
            "knowledge_error_arcsec_p95": None, "final_mode": None}


def run(args: argparse.Namespace) -> int:
    from tools.campaigns.engine import Engine
    if args.duration is not None and not args.duration > 0:
        raise ValueError(f"--duration must be > 0, got {args.duration}")
    if args.jobs is not None:
        if args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        if args.scheduler is not None:
            raise ValueError("--jobs and --scheduler: give one (the scheduler's cluster has its own workers)")
        args.workers = args.workers or args.jobs
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise ValueError(f"--run-timeout must be > 0, got {args.run_timeout}")
    scn = scenario.load(args.scenario)                   # a bad scenario fails before any run starts
    faults = load_campaign(args.campaign, args.scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [None, *faults]
    root = args.out.resolve()
    dirs = [root / "runs" / ("00-fault-free" if i == 0 else f"{i:02d}") for i in range(len(runs))]
    sim_s = args.duration or (QUICK_DURATION_S if args.quick else scn["scenario"]["duration_s"])
    results: dict[int, dict] = {}
    done = 0

    def on_result(i: int, result: dict) -> None:
        nonlocal done
        row = result if "fault" in result else _error_row(runs[i], result.get("error", "failed"))
        results[i] = row
        bar.update(ok=row["detected"] != "error")
        if i:
            done += 1
            print(f"adcs faults: {done}/{len(faults)} {faults[i - 1]['name']}: detected {row['detected']}", flush=True)
    bar = CampaignProgress("adcs faults", len(runs))            # runs done, failed, rate, ETA on stderr
    try:
        with Engine(args.workers, args.scheduler, label="faults") as engine:
            print(f"adcs faults: {engine.describe()}", file=sys.stderr, flush=True)
            engine.run(_run_spec, [(args.scenario, args.quick, args.duration, f, d) for f, d in zip(runs, dirs)],
                       on_result, args.run_timeout or max(600.0, sim_s), tick=bar.refresh)
    finally:
        bar.close()
    rows = [results[i] for i in range(len(runs))]
    cols = list(rows[0])
    with open(args.out / "faults.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join("" if r[c] is None else str(r[c]) for c in cols) + " |" for r in rows]
    (args.out / "faults.md").write_text("\n".join(lines) + "\n")
    undetected = [r["fault"] for r in rows[1:] if r["detected"] == "no"]
    errors = [r["fault"] for r in rows if r["detected"] == "error"]
    print(json.dumps({"faults": len(faults), "detected": len(faults) - len(undetected) - len(errors),
                      "undetected": undetected, **({"errors": errors} if errors else {}),
                      "table": str(args.out / "faults.md")}))
    return 1 if errors else 0
