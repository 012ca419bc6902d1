"""`adcs sim`: run a scenario, flight software against the plant, and write its results.

Writes to --out DIR: summary.json, bus.log.gz (candump format, simulation time; --bus-log), PNG
plots and truth.csv; a mission also telemetry.csv (each ADCS cycle) and truth.csv holds the pass
windows' truth, reference and estimate at 20 Hz (tools/composition/mission_run.py). Its first line
(stderr) says what runs, for how long and where the results go, before anything heavy is built;
the last (stdout) gives the wall time of the run loop and of the rest; ``--json`` prints the
summary instead. A thin layer on the Python API, tools/api.py (docs/api.md).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from bus.buslog import LOG_FILES
from flightsw.tmtc import keys
from tools import api, scenario
from tools.commands.cli import finite_positive
from tools.commands.parsers import command_parser
from tools import realtime_priority

DEFAULT_SCENARIO = "mission"


def register(sub) -> None:
    p = command_parser(sub, "sim", "run a scenario (flight software against the plant)", __doc__)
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
    realtime_priority.add_argument(p)
    p.add_argument("--bus-log", choices=tuple(LOG_FILES), default="gz",
                   help="bus log in OUT: gz (bus.log.gz, default), text (bus.log) or none; candump format")
    p.add_argument("--firmware", choices=scenario.FIRMWARES, default=None,
                   help="wheel controller firmware: the Python reference, the C build, or the C board build on "
                        "an emulated Cortex-M per wheel (qemu) or real boards on [wheel] board_channels (slcan), "
                        "docs/processor-in-the-loop.md; overrides [wheel] firmware")
    p.add_argument("--engine", choices=scenario.ENGINES, default=None,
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
    p.add_argument("--json", action="store_true",
                   help="print the summary (summary.json plus out, wall_s, setup_s) as JSON on stdout")
    keys.add_key_args(p, "MAVLink signing key file (32 raw bytes or 64 hex digits, mode 0600); default: a fresh "
                         "key for the run in OUT/mavlink.key (mode 0600)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not (args.speed > 0 and math.isfinite(args.speed)):
        raise ValueError(f"--speed {args.speed}: expected a finite real-time speed factor > 0")
    realtime_priority.apply_from_args(args, "adcs sim")
    mavlink = (lambda out: _link(args, out)) if getattr(args, "mavlink", None) else None
    summary = api.simulate(args.scenario, out=args.out, duration=args.duration, seed=args.seed,
                           firmware=args.firmware, engine=args.engine, bus_log=args.bus_log, interface=args.interface,
                           channel=args.channel, realtime=args.realtime, speed=args.speed,
                           busy_wait=args.busy_wait, mavlink=mavlink, progress=True, announce=sys.stderr)
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=2))
    else:
        print(f"adcs sim: {summary['scenario']}: {summary['simulated_s']:g} s simulated in {summary['wall_s']:.1f} s "
              f"({summary['real_time_factor']}x real time), {summary['setup_s']:.1f} s more to set up and write "
              f"the outputs; results in {summary['out']}/")
    return 0


def _link(args: argparse.Namespace, out: Path) -> tuple[str, bytes]:
    """The link's endpoint and key; writes out/mavlink-link.json so the ground tools find both (the
    key's file; none for a passphrase, which the tools are given again). A port in use is refused
    before the pointer of the run that holds it is overwritten."""
    from flightsw.tmtc import endpoint
    from flightsw.tmtc.link import bind_socket
    from tools.ground.station import POINTER_FILE     # the file the ground tools read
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
    POINTER_FILE.parent.mkdir(parents=True, exist_ok=True)
    POINTER_FILE.write_text(json.dumps({"endpoint": str(end), "key": str(key_path.resolve()) if key_path else None}) + "\n")
    return str(end), key
