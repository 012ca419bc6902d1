"""`adcs sim`: run a scenario, flight software against the plant, and write its results.

Writes to --out DIR: summary.json, bus.log.gz (candump format, simulation time; --bus-log), and PNG plots;
a mission also telemetry.csv (each ADCS cycle) and truth.csv (the pass windows' truth, reference and
estimate at 20 Hz: tools/composition/mission_run.py).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from bus import buslog
from bus.receiver import total_rejects
from flightsw.tmtc import keys
from tools.composition import mission_run, sensors_run
from tools import scenario
from tools.analysis import outdir, plots, progress
from tools.commands.cli import finite_positive
from tools.analysis.wheel_analysis import analyse
from tools.composition.wheel_engine import wheel_system

DEFAULT_SCENARIO = "mission"


def register(sub) -> None:
    p = sub.add_parser("sim", help="run a scenario (flight software against the plant)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help=f"scenario name in tools/scenarios or a .toml path (default {DEFAULT_SCENARIO})")
    p.add_argument("--out", type=Path, default=None, help="output folder (default out/<scenario>-<time>)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--duration", type=float, default=None, help="cut the scenario short (simulated s)")
    p.add_argument("--realtime", action="store_true", help="pace SYNC by the wall clock instead of lockstep")
    p.add_argument("--speed", type=finite_positive, default=1.0,
                   help="real-time speed factor (with --realtime), a finite number > 0")
    p.add_argument("--busy-wait", action="store_true",
                   help="with --realtime: poll between ticks instead of sleeping (one core at 100 %%, "
                        "no late wake-ups)")
    p.add_argument("--bus-log", choices=tuple(buslog.LOG_FILES), default="gz",
                   help="bus log in OUT: gz (bus.log.gz, default), text (bus.log) or none; candump format")
    p.add_argument("--firmware", choices=("python", "c"), default=None,
                   help="wheel controller firmware: the Python reference or the C build (overrides [wheel] firmware)")
    p.add_argument("--engine", choices=("python", "c"), default=None,
                   help="what carries the 5 ms path: the pure-Python reference or the C engine (overrides "
                        "[engine] kind; default: c where it builds, docs/tick-engine.md)")
    p.add_argument("--interface", default=None, help="python-can interface (default: scenario, then python-can config)")
    p.add_argument("--channel", default=None, help="python-can channel")
    p.add_argument("--mavlink", default=None, metavar="ENDPOINT",
                   help="expose the flight software's MAVLink link (kind mission): udpin:127.0.0.1:14560 listens "
                        "for the adcs tools, udpout:127.0.0.1:14550 sends to a ground station listening there "
                        "(QGroundControl, mavproxy.py --master udpin:127.0.0.1:14550). Lockstep runs as fast as "
                        "it can and rushes simulated time past a person: add --realtime to watch the mission "
                        "at the pace of the wall clock")
    keys.add_key_args(p, "MAVLink signing key file (32 raw bytes or 64 hex digits, mode 0600); default: a fresh "
                         "key for the run in OUT/mavlink.key (mode 0600)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    overrides: dict = {"scenario": {}}
    if args.seed is not None:
        overrides["scenario"]["seed"] = args.seed
    if args.duration is not None:
        overrides["scenario"]["duration_s"] = args.duration
    if args.firmware is not None:
        overrides["wheel"] = {"firmware": args.firmware}
    if args.engine is not None:
        overrides["engine"] = {"kind": args.engine}
    if not (args.speed > 0 and math.isfinite(args.speed)):
        raise ValueError(f"--speed {args.speed}: expected a finite real-time speed factor > 0")
    scn = scenario.load(args.scenario, overrides)
    kind = scn["scenario"]["kind"]
    if getattr(args, "mavlink", None) and kind != "mission":
        raise ValueError(f"--mavlink: scenario {scn.name} is of kind {kind}, which has no flight software "
                         "link; expected a scenario of kind mission")
    if args.speed != 1.0 and not args.realtime:
        raise ValueError(f"--speed {args.speed:g}: has no effect without --realtime (lockstep runs as fast "
                         "as it can); expected --realtime --speed F")
    out = args.out or Path("out") / f"{scn.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    with outdir.claim(out):
        return _run(args, scn, out)


def _run(args: argparse.Namespace, scn: scenario.Scenario, out: Path) -> int:
    bar = progress.bar(f"adcs sim {scn.name}", scn.tick_s)
    try:
        code = _run_with(args, scn, out, bar)
    except BaseException:
        bar.close(complete=False)
        raise
    return code


def _run_with(args: argparse.Namespace, scn: scenario.Scenario, out: Path, bar) -> int:
    if scn["scenario"]["kind"] in ("plant", "mission"):
        runner = sensors_run if scn["scenario"]["kind"] == "plant" else mission_run
        options = {"realtime": args.realtime, "speed": args.speed, "busy_wait": args.busy_wait,
                   "bus_log": args.bus_log}
        if getattr(args, "mavlink", None):
            options["mavlink"] = _link(args, out)
        summary = runner.run(scn, out, args.interface, args.channel, bar, **options)
        wall = summary.pop("wall_s")
        return _finish(out, summary, wall, bar)
    system = wheel_system(scn, args.interface, args.channel, log_path=buslog.log_path(out, args.bus_log),
                          realtime=args.realtime)
    data = system.run(realtime=args.realtime, speed=args.speed, progress=bar, busy_wait=args.busy_wait)
    a = scn["analysis"]
    open_loop, closed_loop = analyse(scn.timeline, data.speed_rad_s, scn.tick_s,
                                     a["steady_window_s"], a["settle_band_rpm"])
    sim_s = scn.n_ticks * scn.tick_s
    summary = {
        "scenario": scn.name, "seed": scn["scenario"]["seed"], "simulated_s": sim_s,
        "firmware": scn["wheel"]["firmware"], "engine": system.engine_name,
        "open_loop": open_loop, "closed_loop": closed_loop,
        "bus_load_pct": round(data.bus_load_pct, 3), "frames": data.frames,
        "frames_rejected": total_rejects(data.rejects), "real_time_factor": round(sim_s / data.wall_s, 1),
    }
    if data.realtime is not None:
        summary["realtime"] = data.realtime
    plots.wheel_steps(out / "wheel_steps.png", open_loop, closed_loop, data.speed_rad_s, scn.tick_s)
    return _finish(out, summary, data.wall_s, bar)


def _link(args: argparse.Namespace, out: Path) -> tuple[str, bytes]:
    """The link's endpoint and key; writes out/mavlink-link.json so the ground tools find both (the
    key's file; none for a passphrase, which the tools are given again). A port in use is refused
    before the pointer of the run that holds it is overwritten."""
    from flightsw.tmtc import endpoint
    from flightsw.tmtc.link import bind_socket
    end = endpoint.parse(args.mavlink, "udpin")
    if end.port == 0:
        raise ValueError(f"--mavlink {args.mavlink}: expected a named port: udpin:127.0.0.1:PORT (listen) or "
                         "udpout:127.0.0.1:PORT (send to a ground station)")
    if end.kind == "udpin":
        bind_socket(end).close()                 # ValueError naming the port if it is in use
    key = keys.resolve_key(args.key, args.passphrase, args.passphrase_file)
    key_path: Path | None = Path(args.key) if args.key else None
    if key is None:
        key_path = out / "mavlink.key"
        key_path.unlink(missing_ok=True)
        key = keys.write_new_key(key_path)
    pointer = Path("out") / "mavlink-link.json"
    pointer.parent.mkdir(parents=True, exist_ok=True)
    pointer.write_text(json.dumps({"endpoint": str(end), "key": str(key_path.resolve()) if key_path else None}) + "\n")
    return str(end), key


def _finish(out: Path, summary: dict, wall_s: float, bar: progress.Progress | None = None) -> int:
    if bar is not None:
        bar.close(complete=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"adcs sim: {summary['scenario']}: {summary['simulated_s']:g} s simulated in {wall_s:.2f} s "
          f"({summary['real_time_factor']}x real time); results in {out}/")
    return 0
