"""`adcs faults`: a fault campaign against the mission, and what the flight software made of each.

Each fault runs the default mission scenario once, whole (tumbling start, detumbling, sun tracking,
the imaging and target passes), beside one fault-free run; ``--quick`` runs instead the quiet start
(``quiet_start``: at rest, pointed at the Sun; short flight timeouts, no passes, ``QUICK_DURATION_S``,
no bus log, no plots) with the timed faults no later than ``QUICK_AT_S``, when it has settled into fine sun
tracking (NOMINAL FINE from ~10 s): its figures are those of the phase it reaches, from
``QUICK_AT_S`` on (sun tracking and knowledge; no tumble, so no detumble time; no passes), every
row's over the same span. A timed fault whose onset is at or after the run's end is not flown
(its row says so). Runs are independent and go ``--workers`` at a time; each is deterministic.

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
driver counter shows it); ``injected`` is what the run actually did (the fault, its frames or node,
its onset; for a stuck sensor the VALID flag of the frame it froze on); ``response`` is the events
raised and the final mode (and, for a fault the campaign expects to pass unseen, its ``why_not``).
Beside them, the run's mission figures
(mission_run.py): detumble time, pointing error and stability (p95) in each pass, sun tracking
and knowledge error. Writes DIR/faults.csv and DIR/faults.md, the fault-free run in the first row
(faults.md then says whether it meets the campaign's limits, metrics.DEFAULT_REQUIREMENTS, on the
figures it reached), and each run's own results in DIR/runs/.
"""
from __future__ import annotations

import argparse
import csv
import functools
import json
import sys
from pathlib import Path

from bus.babbler import Babbler
from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from bus.fault_injector import FaultRule
from bus.receiver import total_rejects
from tools import scenario
from tools.commands.parsers import command_parser
from tools.composition import mission_run
from tools.campaigns.fault_campaign import DEFAULT_CAMPAIGN, load_campaign
from tools.campaigns.progress import CampaignProgress

# a quiet start at the nominal attitude (ORC), short flight timeouts (the integration tests' start)
QUIET = {"spacecraft": {"initial_rate_orc_deg_s": [0.0, 0.0, 0.0]},
         "adcs": {"DETUMBLE_HOLD_S": 5.0, "STALE_S": 2.0, "HB_TIMEOUT_S": 2.0}}
FDIR_EVENTS = ("SENSOR_EXCLUDED", "SENSOR_FROZEN", "NODE_SILENT", "WHEEL_SATURATED", "WHEEL_OVER_LIMIT",
               "WHEEL_FRICTION_HIGH", "WHEEL_SEIZED", "ESTIMATOR_DIVERGED", "TORQUER_COIL_OPEN")
QUICK_AT_S = 15.0            # --quick: when the timed faults start; the quiet start is in fine sun tracking by ~10 s
QUICK_DURATION_S = 30.0      # --quick: 15 s after the onset (detection takes 2-6 s: STALE_S, HB_TIMEOUT_S)
def register(sub) -> None:
    p = command_parser(sub, "faults", "run a fault campaign against the mission", __doc__)
    p.add_argument("--campaign", type=Path, default=None,
                   help=f"TOML file with [[fault]] tables (default: the built-in campaign of {len(DEFAULT_CAMPAIGN)} faults)")
    p.add_argument("--out", type=Path, default=Path("out/faults"), help="output folder (default out/faults)")
    p.add_argument("--scenario", default="mission", help="mission-kind scenario (default mission)")
    p.add_argument("--quick", action="store_true",
                   help=f"quiet start instead of the whole scenario: at rest pointed at the Sun, no passes, timed faults "
                        f"by {QUICK_AT_S:g} s, {QUICK_DURATION_S:g} s per run")
    p.add_argument("--duration", type=float, default=None,
                   help=f"simulated seconds per run (default: the scenario's, {QUICK_DURATION_S:g} with --quick)")
    from tools.commands.montecarlo_cmd import add_engine_args
    add_engine_args(p)
    p.add_argument("--jobs", type=int, default=None, dest="jobs", help="the same as --workers (kept for old scripts)")
    p.add_argument("--run-timeout", type=float, default=None,
                   help="wall seconds one run may take before it counts as an error (default: max(600, duration))")
    p.set_defaults(func=run)


@functools.lru_cache(maxsize=8)
def quiet_start(scn_name: str) -> dict:
    """--quick's overrides: short flight timeouts and the spacecraft at rest in inertial space with its
    -Y axis on the Sun (the attitude of NOMINAL fine sun tracking), so the run starts in the phase it
    tests. w_BI = 0 gives, relative to ORC, w_BO = -A_BO w_OI with w_OI = [0, -w_o, 0] in ORC
    (plant/spacecraft.py _initial_state, docs/reference.md "Frames")."""
    import numpy as np
    from flightsw.adcs import quaternion as quat
    from tools.composition.plant_system import make_world
    w0 = make_world(scenario.load(scn_name, {"scenario": {"duration_s": 1.0}})).snapshot(0.0)
    y = -np.asarray(w0.sun_eci) / np.linalg.norm(w0.sun_eci)
    x = np.cross(y, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    a_bi = np.array([x, y, np.cross(x, y)])                  # rows: body axes in ECI
    w_bo = -(a_bi @ np.asarray(w0.dcm_eci_to_orc).T @ np.array([0.0, -w0.orbit_rate_rad_s, 0.0]))
    return {"spacecraft": {"initial_attitude": "quaternion", "initial_q_bi": [float(v) for v in quat.from_dcm(a_bi)],
                           "initial_rate_orc_deg_s": [float(np.degrees(v)) for v in w_bo]},
            "adcs": dict(QUIET["adcs"])}


def _start_s(fault: dict | None, quick: bool) -> float:
    """When the fault starts (0: from the start)."""
    if fault is None or fault["kind"] not in ("silence", "sensor"):
        return 0.0
    at = float(fault.get("at_s", 0.0))
    return min(at, QUICK_AT_S) if quick else at


def _setup(fault: dict | None, start: float, seen: dict):
    """The run's fault injection and the per-tick watch of the receivers' reject counters."""
    def setup(system, app):
        seen["system"] = system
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
        silence_tick = round(start / TICK_S) if fault is not None and fault["kind"] == "silence" else -1

        def hook(tick: int) -> None:
            if tick == silence_tick:
                system.silence(fault["node"])
            if "rejected_s" not in seen and tick % 20 == 0 and sum(total_rejects(system.rejects()).values()):
                seen["rejected_s"] = tick * TICK_S
        return hook
    return setup


# the table's columns judged by the campaign's limits (tools/campaigns/metrics.py DEFAULT_REQUIREMENTS)
LIMITED = {"detumble_time_s": "detumble_time_s", "sun_tracking_error_deg_p95": "sun_tracking_error_deg_p95",
           "imaging_pointing_arcsec_p95": "imaging.pointing_error_arcsec_p95",
           "imaging_stability_arcsec_s_p95": "imaging.stability_arcsec_s_p95",
           "target_pointing_arcsec_p95": "target.pointing_error_arcsec_p95",
           "target_stability_arcsec_s_p95": "target.stability_arcsec_s_p95"}


def limits_line(row: dict) -> str:
    """Whether a row (the fault-free one) meets the campaign's limits on the figures it has."""
    from tools.campaigns.metrics import DEFAULT_REQUIREMENTS
    reqs = {r.metric: r for r in DEFAULT_REQUIREMENTS}
    met, missed, unmeasured = [], [], []
    for col, metric in LIMITED.items():
        req, value = reqs[metric], row.get(col)
        ok = req.passes(value)
        (unmeasured if ok is None else met if ok else missed).append(f"{col} {'' if value is None else value} "
                                                                      f"({req.text().split(' ', 1)[1]})")
    return (f"{row['fault']}: " + ("meets every limit it reached" if not missed else "MISSES " + "; ".join(missed))
            + (f": {'; '.join(met)}" if met and not missed else "")
            + (f". Not evaluated (not reached): {', '.join(c.split(' ')[0] for c in unmeasured)}" if unmeasured else "")
            + ".")


def injected(fault: dict | None, start: float, end_s: float, system) -> str:
    """What the run actually injected (a stuck sensor: the VALID flag of the frame it froze on)."""
    if fault is None:
        return "nothing"
    kind = fault["kind"]
    if kind == "bus":
        return f"{fault['fault']} {fault['probability']:g} of {', '.join(fault['frames'])} from 0 s"
    if kind == "babble":
        return f"{fault['per_tick']} frames a tick on id 0x{fault['id']:03X} from 0 s"
    if kind == "device":
        return "; ".join(f"{sec}.{k} = {v}" for sec, vals in fault["overrides"].items() for k, v in vals.items()) + " from 0 s"
    what = f"{fault['node']} silent" if kind == "silence" else f"{fault['sensor']} {fault['mode']}"
    if start >= end_s:
        return f"not flown: {what} from {start:g} s, after the run's {end_s:g} s"
    if kind == "sensor" and fault["mode"] == "stuck":
        node = getattr(system, "sensors", {}).get(fault["sensor"])
        held = getattr(node, "_held", {})                # plant/devices/sensor_fault.py: the frozen frames
        cat = default_catalogue()
        valid = sorted({f[i] for fid, f in held.items() for i, sig in enumerate(cat.by_id[fid].signals)
                        if sig.name == "VALID"})
        if valid:
            what += f" on frames of VALID {'/'.join(map(str, valid))}"
    return f"{what} from {start:g} s"


def _after(telemetry: Path, start_s: float) -> dict:
    """Sun tracking and knowledge p95 from telemetry.csv rows at or after ``start_s``, as mission_run.py
    defines them (NOMINAL fine tracking in sunlight; NOMINAL)."""
    import numpy as np
    with open(telemetry, newline="") as f:
        rows = [r for r in csv.DictReader(f) if "mode" in r and float(r["t_s"]) >= start_s and r["mode"] == "NOMINAL"]
    sun = [float(r["sun_err_deg"]) for r in rows if r["submode"] == "FINE" and r["eclipse"] == "False"
           and r["sun_err_deg"] not in ("", "nan")]
    know = [float(r["knowledge_err_arcsec"]) for r in rows if r["knowledge_err_arcsec"] not in ("", "nan")]
    return {"sun_tracking_error_deg_p95": round(float(np.percentile(sun, 95)), 3) if sun else None,
            "knowledge_error_arcsec_p95": round(float(np.percentile(know, 95)), 1) if know else None}


def _window_figures(windows: list[dict]) -> dict:
    out = {}
    for mode in ("IMAGING", "TARGET"):
        w = next((w for w in windows if w["mode"] == mode), {})
        out[f"{mode.lower()}_pointing_arcsec_p95"] = w.get("pointing_error_arcsec_p95")
        out[f"{mode.lower()}_stability_arcsec_s_p95"] = w.get("stability_arcsec_s_p95")
    return out


def run_one(scn_name: str, quick: bool, duration_s: float | None, fault: dict | None, out: Path) -> dict:
    """One run of the campaign (picklable arguments: it may run in a worker process)."""
    over = {k: dict(v) for k, v in quiet_start(scn_name).items()} if quick else {}
    for section, values in (fault or {}).get("overrides", {}).items():
        over.setdefault(section, {}).update(values)
    start = _start_s(fault, quick)
    if fault is not None and fault["kind"] == "sensor":
        over.setdefault(fault["sensor"], {}).update({"fault": fault["mode"], "fault_at_s": start})
    if duration_s is not None or quick:
        over["scenario"] = {"duration_s": duration_s or QUICK_DURATION_S}
    scn = scenario.load(scn_name, over)
    end_s = scn.n_ticks * TICK_S
    name = fault["name"] if fault else "fault-free"
    if fault is not None and fault["kind"] in ("silence", "sensor") and start >= end_s:
        return {**_error_row(fault, f"not flown: its onset {start:g} s is at or after the run's end"),
                "detected": "not flown", "injected": injected(fault, start, end_s, None)}
    if quick:
        scn.windows.clear()
    out.mkdir(parents=True, exist_ok=True)
    seen: dict = {}
    summary = mission_run.run(scn, out, None, None, None, setup=_setup(fault, start, seen),
                              bus_log="none" if quick else "gz", plots_too=not quick)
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
    figures = {"sun_tracking_error_deg_p95": summary["sun_tracking_error_deg_p95"],
               "knowledge_error_arcsec_p95": summary["knowledge_error_arcsec_p95_nominal"]}
    if quick:                        # the phase the quick run reaches: from the timed faults' onset on
        figures = _after(out / "telemetry.csv", min(QUICK_AT_S, end_s))
    return {"fault": name, "detected": "yes" if detected else "no",
            "time_to_detect_s": round(min(times) - start, 2) if times else None,
            "injected": injected(fault, start, end_s, seen.get("system")),
            "response": "; ".join(response + [f"final mode {final_mode}"]
                                  + ([f"not detected: {fault['why_not']}"] if fault and not detected
                                     and fault.get("why_not") else [])),
            "detumble_time_s": None if quick else summary["detumble_time_s"],     # quick: no tumble to measure
            **_window_figures(summary["windows"]), **figures, "final_mode": final_mode}


def _run_spec(spec: tuple) -> dict:
    """``run_one`` on one tuple of arguments (the engine's task)."""
    return run_one(*spec)


def _error_row(fault: dict | None, error: str) -> dict:
    """The table row of a run that raised or whose worker died: the same columns, the error as response."""
    return {"fault": fault["name"] if fault else "fault-free", "detected": "error", "time_to_detect_s": None,
            "injected": "", "response": error, "detumble_time_s": None, **_window_figures([]), "sun_tracking_error_deg_p95": None,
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
    head = ([f"Quick run: the quiet start, {sim_s:g} s, timed faults from {min(QUICK_AT_S, sim_s):g} s; sun "
             f"tracking and knowledge over {min(QUICK_AT_S, sim_s):g}-{sim_s:g} s (the phase it reaches), no tumble, "
             "no passes.", ""] if args.quick else [])
    (args.out / "faults.md").write_text("\n".join([*head, *lines, "", limits_line(rows[0])]) + "\n")
    print(f"adcs faults: {limits_line(rows[0])}", file=sys.stderr)
    undetected = [r["fault"] for r in rows[1:] if r["detected"] == "no"]
    errors = [r["fault"] for r in rows if r["detected"] == "error"]
    unflown = [r["fault"] for r in rows if r["detected"] == "not flown"]
    print(json.dumps({"faults": len(faults), "detected": len(faults) - len(undetected) - len(errors) - len(unflown),
                      "undetected": undetected, **({"errors": errors} if errors else {}),
                      **({"not_flown": unflown} if unflown else {}),
                      "table": str(args.out / "faults.md")}))
    return 1 if errors else 0
