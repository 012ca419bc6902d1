"""`adcs fsw` and `adcs plant`: the two sides of a mission as separate OS processes on one bus.

    adcs bus hub --port 29536                                   # the bus (or a real socketcand/adapter)
    adcs fsw   --scenario mission --interface socketcand --channel can0 --host 127.0.0.1 --port 29536
    adcs plant --scenario mission --interface socketcand --channel can0 --host 127.0.0.1 --port 29536

`adcs fsw` is the flight host (OBC drivers, ADCS application, wheel controllers): it serves SYNC
until the scenario's last tick and sends TICK_DONE_OBC after each. `adcs plant` is the plant host,
the time master and the bus recorder: in lockstep it sends SYNC(k+1) once TICK_DONE_PLANT(k) and
TICK_DONE_OBC(k) are in; with --realtime it paces SYNC by the wall clock and waits for nobody.
Start `adcs fsw` first: a flight side that misses SYNC(0) never reports tick 0 and the plant's
lockstep times out naming it.

At exit each side prints one JSON line (the last line of standard output): its receivers'
reject counters by reason (lost, repeated, reordered or corrupt frames show up there), frame
counts, and the side's result (flight: ADCS mode and events; plant: truth state, bus frames).
"""
from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import time
from pathlib import Path

from bus import buslog
from bus.catalogue import default_catalogue
from bus.clock import LockstepTimeout
from bus.contract import TICK_S
from bus.host import NodeHost
from bus.socketcand_hub import DEFAULT_PORT, LOOPBACK
from bus.transport import open_bus
from flightsw.tmtc import keys
from tools import api, realtime_priority, scenario
from tools.analysis import outdir, progress
from tools.commands.cli import finite_positive, port_number
from tools.commands.parsers import command_parser
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

DEFAULT_SCENARIO = "mission"
START_TIMEOUT_S = 60.0       # flight side: longest wait for the first SYNC
IDLE_TIMEOUT_S = 5.0         # flight side: longest silence once running
EXIT_FAILED = 1
EXIT_TERMINATED = 143        # 128 + SIGTERM
SOCKETCAND_LOGGER = "can.interfaces.socketcand.socketcand"   # warns at every partial TCP read


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help=f"scenario name in tools/scenarios or a .toml path (default {DEFAULT_SCENARIO})")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--duration", type=float, default=None, help="cut the scenario short (simulated s)")
    p.add_argument("--interface", default=None, help="python-can interface (default: the scenario's [bus] interface)")
    p.add_argument("--channel", default=None, help="python-can channel (socketcand: the hub's channel name)")
    p.add_argument("--host", default=None, help=f"socketcand server host (default {LOOPBACK})")
    p.add_argument("--port", type=port_number, default=None, help=f"socketcand server port (default {DEFAULT_PORT})")
    p.add_argument("--realtime", action="store_true",
                   help="SYNC paced by the wall clock: the plant sends it and waits for nobody; the flight "
                        "side serves it as in lockstep")
    p.add_argument("--speed", type=finite_positive, default=1.0,
                   help="real-time speed factor (with --realtime), a finite number > 0")
    realtime_priority.add_argument(p, realtime_priority.PROCESS_HELP)


def register_fsw(sub) -> None:
    f = command_parser(sub, "fsw", "run the flight software host alone on a bus (separate process)", __doc__)
    _common(f)
    f.add_argument("--start-timeout", type=finite_positive, default=START_TIMEOUT_S,
                   help=f"seconds to wait for the first SYNC (default {START_TIMEOUT_S:g})")
    f.add_argument("--idle-timeout", type=finite_positive, default=IDLE_TIMEOUT_S,
                   help=f"seconds of bus silence that end the run (default {IDLE_TIMEOUT_S:g})")
    f.add_argument("--mavlink", default=None, metavar="ENDPOINT",
                   help="expose the MAVLink ground link, e.g. udpin:127.0.0.1:14560 (with --realtime on the "
                        "plant side its streams run on the wall clock)")
    keys.add_key_args(f, "MAVLink signing key file (this, --passphrase or --passphrase-file is required with --mavlink)")
    f.set_defaults(func=run_fsw)


def register_plant(sub) -> None:
    p = command_parser(sub, "plant", "run the plant, time master and bus recorder alone on a bus", __doc__)
    _common(p)
    p.add_argument("--out", type=Path, default=None, help="folder for bus.log and plant.json (default: none)")
    p.add_argument("--bus-log", choices=tuple(buslog.LOG_FILES), default="text",
                   help="bus log in OUT: text (bus.log, default: readable while the run goes), gz or none")
    p.add_argument("--busy-wait", action="store_true",
                   help="with --realtime: poll between ticks instead of sleeping (one core at 100 %%; only "
                        "with a core to spare for the flight side and the hub)")
    p.add_argument("--timeout", type=finite_positive, default=10.0,
                   help="lockstep: seconds to wait for a TICK_DONE before naming the silent side (default 10)")
    p.set_defaults(func=run_plant)


def _scenario(args: argparse.Namespace) -> scenario.Scenario:
    scn = api.load(args.scenario, duration=args.duration, seed=args.seed)
    if scn["scenario"]["kind"] != "mission":
        raise ValueError(f"adcs {args.command}: scenario {scn.name} is of kind {scn['scenario']['kind']}; "
                         "the flight/plant split needs kind mission")
    realtime_priority.apply_from_args(args, f"adcs {args.command}", needs_realtime=False)
    return scn


def _bus(args: argparse.Namespace, scn: scenario.Scenario) -> tuple[str, str, dict]:
    """Interface, channel and extra python-can arguments; socketcand defaults to the hub on
    127.0.0.1:DEFAULT_PORT and gets low-latency TCP (TCP_NODELAY and QUICKACK)."""
    interface = args.interface or scn["bus"]["interface"]
    channel = args.channel or scn["bus"]["channel"]
    if interface in ("lockstep", "virtual"):
        raise ValueError(f"interface {interface} does not cross processes; use socketcand (a hub: "
                         "`adcs bus hub`) or a real adapter (socketcan, pcan, ...)")
    options = {k: v for k, v in (("host", args.host), ("port", args.port)) if v is not None}
    if interface == "socketcand":
        options.setdefault("host", LOOPBACK)
        options.setdefault("port", DEFAULT_PORT)
        options["tcp_tune"] = True
    return interface, channel, options


def _quiet_transport() -> None:
    logging.getLogger(SOCKETCAND_LOGGER).setLevel(logging.ERROR)


def _terminate_cleanly() -> None:
    """SIGTERM unwinds like an exception, so logs are closed and the report printed."""
    def handler(signum, frame):
        raise SystemExit(EXIT_TERMINATED)
    signal.signal(signal.SIGTERM, handler)


def _report(result: dict) -> None:
    sys.stdout.write(json.dumps(result, sort_keys=True) + "\n")
    sys.stdout.flush()


def run_fsw(args: argparse.Namespace) -> int:
    _quiet_transport()
    _terminate_cleanly()
    scn = _scenario(args)
    cat = default_catalogue()
    nodes, app = build_flight(cat, scn)
    link = None
    if args.mavlink:
        from flightsw.tmtc.link import MavlinkLink
        key = keys.resolve_key(args.key, args.passphrase, args.passphrase_file)
        if key is None:
            raise ValueError("--mavlink needs --key FILE (32 raw bytes or 64 hex digits), --passphrase or "
                             "--passphrase-file: there is no default key")
        link = MavlinkLink(app, args.mavlink, key)
        nodes.append(link)
    interface, channel, options = _bus(args, scn)
    bus = open_bus(interface, channel, **options)
    host = NodeHost(bus, cat, nodes, "TICK_DONE_OBC", "flightsw", scn.secoc)
    host.measure_busy = True
    if link is not None:
        link.host = host
    last = scn.n_ticks - 1
    code, error, start = 0, None, time.perf_counter()
    try:
        first = bus.recv(args.start_timeout)
        if first is None:
            raise TimeoutError(f"no frame within {args.start_timeout} s (is `adcs plant` running?)")
        host.handle(first)
        host.serve(last, args.idle_timeout)
    except TimeoutError as exc:
        code, error = EXIT_FAILED, str(exc)
    finally:
        wall = time.perf_counter() - start
        bus.shutdown()
        if link is not None:
            link.close()
        _report({"side": "fsw", "scenario": scn.name, "ticks_done": host.tick + 1, "ticks": scn.n_ticks,
                 "frames_in": host.frames_in, "rejects": dict(host.rejects), "error": error,
                 "mode": app.modes.mode,
                 "mode_history": [[round(t, 3), m, r] for t, m, r in app.modes.history],
                 "events": [[round(e.t_s, 3), e.name, e.severity] for e in app.events],
                 "wall_s": round(wall, 3), "busy_s": round(host.busy_s, 3)})
    if error:
        print(f"adcs fsw: error: {error}", file=sys.stderr)
    return code


def run_plant(args: argparse.Namespace) -> int:
    _quiet_transport()
    _terminate_cleanly()
    scn = _scenario(args)
    if args.out is None:
        return _run_plant(args, scn, None)
    with outdir.claim(args.out):
        return _run_plant(args, scn, buslog.log_path(args.out, args.bus_log))


def _run_plant(args: argparse.Namespace, scn: scenario.Scenario, log_path: Path | None) -> int:
    interface, channel, options = _bus(args, scn)
    system = PlantSystem(scn, interface, channel, log_path=log_path,
                         bus_options=options, remote_participants=["TICK_DONE_OBC"])
    system.master.timeout_s = args.timeout
    code, error, realtime = 0, None, None
    bar = progress.bar(f"adcs plant {scn.name}")       # on stderr: stdout is the report
    start = time.perf_counter()
    try:
        system.run(realtime=args.realtime, speed=args.speed, busy_wait=args.busy_wait, progress=bar)
        realtime = system.realtime
    except LockstepTimeout as exc:
        code, error = EXIT_FAILED, str(exc)
    finally:
        bar.close(complete=error is None and sys.exc_info()[0] is None)
        wall = time.perf_counter() - start
        end_s = scn.n_ticks * TICK_S
        result = {"side": "plant", "scenario": scn.name, "ticks": scn.n_ticks, "simulated_s": end_s,
                  "frames": system.recorder.frames, "rejects": system.rejects(), "error": error,
                  "q_bi": [float(x) for x in system.truth.q_bi],
                  "w_bi_sbc": [float(x) for x in system.truth.w_bi_sbc],
                  "wall_s": round(wall, 3), "real_time_factor": round(end_s / wall, 2) if wall else None,
                  "realtime": realtime, "bus_log": str(log_path) if log_path else None}
        if args.out is not None:
            (args.out / "plant.json").write_text(json.dumps(result, indent=2) + "\n")
        _report(result)
    if error:
        print(f"adcs plant: error: {error}", file=sys.stderr)
    return code
