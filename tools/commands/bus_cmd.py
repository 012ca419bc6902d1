"""`adcs bus`: read a bus log (any format python-can's LogReader knows: candump .log, .asc, .blf, ...).

    adcs bus decode FILE   every frame by name and signal (scaled by the DBC, via cantools)
    adcs bus stats FILE    counts and rates per frame, frames rejected by reason, and the arbitration
                           model's figures (bus/arbitration.py): bus load with the frames' actual
                           bit stuffing, worst latency per id, ticks that would overflow; each
                           valid SYNC in the log starts a tick whose frames contend at its instant
    adcs bus hub [--port P]   a socketcand-protocol hub on 127.0.0.1 (a bus between processes)
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from bus.arbitration import Arbiter, tick_done_ids
from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from bus.load import NOMINAL_BITRATE, BusLoad
from bus.nodes import SYNC_ID
from bus.receiver import Receiver
from bus.socketcand_hub import DEFAULT_MAX_CLIENTS, DEFAULT_PORT
from tools import realtime_priority
from tools.analysis.bus_log_reader import read_bus_log
from tools.commands.cli import port_number, positive_int
from tools.commands.parsers import actions, command_parser

def register(sub) -> None:
    bsub = actions(command_parser(sub, "bus", "decode a bus log or count what is in it", __doc__), "bus_command")
    d = bsub.add_parser("decode", help="print frames by name and signal")
    d.add_argument("file", type=Path)
    d.add_argument("--json", action="store_true", help="one JSON object per line")
    d.add_argument("--limit", type=positive_int, default=None, help="stop after N frames")
    d.set_defaults(func=decode)
    s = bsub.add_parser("stats", help="counts, rates, load, rejects by reason")
    s.add_argument("file", type=Path)
    s.add_argument("--json", action="store_true")
    s.add_argument("--bitrate", type=positive_int, default=NOMINAL_BITRATE,
                   help=f"nominal bit rate for the load figure, bit/s > 0 (default {NOMINAL_BITRATE})")
    s.set_defaults(func=stats)
    h = bsub.add_parser("hub", help="run a socketcand-protocol hub on 127.0.0.1 until Ctrl-C")
    h.add_argument("--port", type=port_number, default=DEFAULT_PORT,
                   help=f"TCP port (default {DEFAULT_PORT}; 0: a free one, printed)")
    h.add_argument("--max-clients", type=positive_int, default=DEFAULT_MAX_CLIENTS,
                   help=f"connections served at once; more are refused (default {DEFAULT_MAX_CLIENTS})")
    h.add_argument("--quiet", action="store_true", help="do not log connections")
    h.add_argument("--no-arbitration", action="store_true",
                   help="forward every frame at once instead of modelling arbitration and bit time per tick "
                        "(bus/arbitration.py; the model: 1 Mbit/s, 5 ms ticks)")
    realtime_priority.add_argument(h, "for lockstep runs across processes: ")
    h.set_defaults(func=hub)


def decode(args: argparse.Namespace) -> int:
    cat = default_catalogue()
    out = sys.stdout
    for i, msg in enumerate(read_bus_log(args.file)):
        if args.limit is not None and i >= args.limit:
            break
        spec = cat.by_id.get(msg.arbitration_id)
        if spec is None or len(msg.data) != spec.length:
            name, signals = "UNKNOWN", {"data": bytes(msg.data).hex()}
        else:
            name, signals = cat.decode_physical(msg)
            signals = {k: (str(v) if not isinstance(v, (int, float)) else v) for k, v in signals.items()}
        if args.json:
            out.write(json.dumps({"t_s": msg.timestamp, "id": msg.arbitration_id, "name": name,
                                  "signals": signals}) + "\n")
        else:
            sig = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in signals.items())
            out.write(f"{msg.timestamp:12.6f}  {msg.arbitration_id:03X}  {name:<16} {sig}\n")
    return 0


def stats(args: argparse.Namespace) -> int:
    cat = default_catalogue()
    receiver = Receiver(cat)
    load = BusLoad(args.bitrate)
    model = Arbiter(args.bitrate, tick_done_ids(cat))
    sync_check = Receiver(cat).checker(cat.by_id[SYNC_ID])
    names: Counter = Counter()
    first = last = None
    for msg in read_bus_log(args.file):
        first = msg.timestamp if first is None else first
        last = msg.timestamp
        load.add(msg.arbitration_id, min(msg.dlc, 8))
        data = bytes(msg.data[:8]) if not msg.is_remote_frame else b""
        if msg.arbitration_id == SYNC_ID and not msg.is_extended_id and sync_check(msg) is not None:
            model.end_tick()
            model.open_tick(SYNC_ID, data)
        else:
            model.queue(msg.arbitration_id & 0x7FF, data, None)
        spec = cat.by_id.get(msg.arbitration_id)
        names[spec.name if spec else f"0x{msg.arbitration_id:03X}"] += 1
        receiver.accept(msg)
    duration = (last - first) if first is not None else 0.0
    model.end_tick()
    figures = model.summary()
    result = {
        "file": str(args.file), "frames": sum(names.values()), "duration_s": round(duration, 6),
        "bus_load_pct": figures["bus_load_pct"],
        "bus_load_worst_case_pct": round(load.load_pct(duration), 3),
        "arbitration": {k: v for k, v in figures.items() if k != "per_id"},
        "latency_us_max": {(cat.by_id[int(k, 16)].name if int(k, 16) in cat.by_id else k): v["latency_us_max"]
                           for k, v in figures["per_id"].items()},
        "per_frame": {n: {"count": c, "rate_hz": round(c / duration, 3) if duration else None}
                      for n, c in sorted(names.items())},
        "rejected": {r: receiver.rejects.get(r, 0) for r in sorted(receiver.rejects)},
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        a = result["arbitration"]
        print(f"{result['frames']} frames over {duration:.3f} s, bus load {result['bus_load_pct']} % of "
              f"{args.bitrate} bit/s with the frames' actual bit stuffing ({result['bus_load_worst_case_pct']} % "
              f"worst case); {a['ticks']} ticks of {TICK_S * 1e3:g} ms, {a['overflow_ticks']} would overflow, "
              f"{a['frames_delayed']} frames delayed")
        for n, v in result["per_frame"].items():
            lat = result["latency_us_max"].get(n)
            print(f"  {n:<18} {v['count']:>9}  {v['rate_hz'] or 0:>10.3f} Hz"
                  + (f"  worst latency {lat:8.1f} us" if lat is not None else ""))
        print("rejected: " + (", ".join(f"{k} {v}" for k, v in result["rejected"].items()) or "none"))
    return 0


def hub(args: argparse.Namespace) -> int:
    from bus.socketcand_hub import serve
    realtime_priority.apply_from_args(args, "adcs bus hub", needs_realtime=False)   # the hub's thread inherits it
    try:
        serve(args.port, verbose=not args.quiet, max_clients=args.max_clients,
              arbitration=not args.no_arbitration)
    except OSError as exc:
        raise ValueError(f"--port {args.port}: cannot listen on 127.0.0.1:{args.port} ({exc.strerror or exc}); "
                         "expected a free port (is another hub running? --port 0 picks a free one)") from None
    return 0
