"""`adcs tlm record|watch|export|dump|dialect`: MAVLink telemetry of the flight software, as .tlog files.

    record FILE.tlog   listen to the link until --duration S has passed or it was silent --timeout S;
                       lost packets are counted from the MAVLink sequence numbers
    watch FIELD...     a row of the latest values every --period s (--json: one JSON object a row)
    export FILE.tlog   --csv (one row per message: timestamp (receive time, s since 1970), mavpackettype,
                       a column per field, arrays as field_0..) or --json (the same rows)
    dump FILE.tlog     pymavlink's own mavlogdump with the ADCS dialect registered
    dialect            where the ADCS dialect is; --install puts adcs.xml and the generated adcs.py
                       into pymavlink's dialects/v20 (then MAVLINK_DIALECT=adcs, mavlogdump.py
                       --dialect adcs, mavproxy.py --dialect adcs) and our mode names into
                       ~/.pymavlink/custom_mode_map.json (MAVProxy's prompt and `mode` command name
                       them), --uninstall removes them; neither touches a file or entry it did not write
                       (flightsw/tmtc/dialect_install.py),
                       --export DIR writes DIR/v1.0/adcs.xml with its includes for plain mavgen / MDEF

Exit status: 0 done, 2 bad input, 3 nothing received within --timeout.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import math
import runpy
import sys
import time
from collections import Counter
from pathlib import Path

from tools.commands.parsers import actions, command_parser
from tools.commands.tlm_serve_cmd import register_serve
from tools.ground.station import (EXIT_OK, EXIT_TIMEOUT, GroundLink, TlogWriter, add_link_args, args_key, default_link,
                          read_tlog, seconds)


def register(sub) -> None:
    p = command_parser(sub, "tlm", "record and export MAVLink telemetry (.tlog)", __doc__)
    ts = actions(p, "tlm_command")
    a = ts.add_parser("record", help="record the link's telemetry to a .tlog")
    a.add_argument("file", type=Path)
    a.add_argument("--duration", type=float, default=60.0, help="stop after S wall seconds (default 60)")
    add_link_args(a)
    a.set_defaults(func=run_record)
    a = ts.add_parser("watch", help="live table of chosen fields (MESSAGE.field or MESSAGE.field[i])")
    a.add_argument("fields", nargs="+", help="e.g. HEARTBEAT.custom_mode ADCS_WHEELS.speed_rpm[2]")
    a.add_argument("--duration", type=float, default=float("inf"), help="stop after S wall seconds")
    a.add_argument("--period", type=float, default=1.0, help="a row every S wall seconds (default 1)")
    add_link_args(a)
    a.set_defaults(func=run_watch)
    a = ts.add_parser("export", help="a .tlog as CSV or JSON")
    a.add_argument("file", type=Path)
    fmt = a.add_mutually_exclusive_group(required=True)
    fmt.add_argument("--csv", action="store_true")
    fmt.add_argument("--json", action="store_true")
    a.add_argument("--type", action="append", default=None, help="only this message type (repeatable)")
    a.add_argument("--out", type=Path, default=None, help="output file (default standard output)")
    a.set_defaults(func=run_export)
    a = ts.add_parser("dump", help="pymavlink's mavlogdump with the ADCS dialect")
    a.add_argument("file", type=Path)
    a.add_argument("extra", nargs=argparse.REMAINDER, help="further mavlogdump options")
    a.set_defaults(func=run_dump)
    a = ts.add_parser("dialect", help="install or export the ADCS MAVLink dialect for pymavlink, MAVProxy, mavgen")
    what = a.add_mutually_exclusive_group()
    what.add_argument("--install", action="store_true", help="write adcs.xml and adcs.py into pymavlink's dialects/v20")
    what.add_argument("--uninstall", action="store_true", help="remove what --install wrote")
    what.add_argument("--export", type=Path, default=None, metavar="DIR",
                      help="write DIR/v1.0/adcs.xml with its includes (development.xml, common.xml, ...) beside it")
    a.set_defaults(func=run_dialect)
    register_serve(ts)


def record(link: str, path: Path, duration_s: float, timeout_s: float, key: bytes | None = None) -> dict:
    """Record until ``duration_s`` has passed or the link was silent ``timeout_s``; returns counts."""
    tlog = TlogWriter(path)
    try:
        g = GroundLink(link, key)
    except BaseException:
        tlog.close()
        raise
    g.hooks.append(tlog)
    by_type: Counter = Counter()
    last_seq: dict[tuple[int, int], int] = {}
    lost = 0
    start = time.monotonic()
    first = last = None
    try:
        g.heartbeat()
        while True:
            now = time.monotonic()
            if now - start >= duration_s or now - (last if last is not None else start) >= timeout_s:
                break
            for m in g.poll(min(0.1, duration_s - (now - start))):
                t = time.monotonic()
                first = t if first is None else first
                last = t
                by_type[m.get_type()] += 1
                src = (m.get_srcSystem(), m.get_srcComponent())
                seq = m.get_seq()
                if src in last_seq:
                    lost += (seq - last_seq[src] - 1) % 256
                last_seq[src] = seq
    finally:
        tlog.close()
        g.close()
    span = (last - first) if first is not None and last > first else 0.0
    return {"file": str(path), "messages": tlog.count, "lost": lost, "malformed": g.bad,
            "seconds": round(time.monotonic() - start, 3),
            "rate_msg_s": round((tlog.count - 1) / span, 1) if span else 0.0,
            "by_type": dict(sorted(by_type.items()))}


def run_record(args: argparse.Namespace) -> int:
    seconds("--duration", args.duration)
    seconds("--timeout", args.timeout)
    if args.file.is_dir():
        raise ValueError(f"tlog {args.file}: is a directory; expected a file path such as {args.file / 'run.tlog'}")
    out = record(args.link or default_link(), args.file, args.duration, args.timeout, args_key(args))
    if args.json:
        print(json.dumps(out))
    else:
        print(f"adcs tlm record: {out['messages']} messages ({out['rate_msg_s']} /s, {out['lost']} lost) "
              f"in {out['seconds']} s to {out['file']}")
    return EXIT_OK if out["messages"] else EXIT_TIMEOUT


def _flat(m, t: float) -> dict:
    row = {"timestamp": round(t, 6), "mavpackettype": m.get_type()}
    for name in m.get_fieldnames():
        v = getattr(m, name)
        if isinstance(v, (bytes, bytearray)):
            v = v.decode("utf-8", "replace").rstrip("\x00")
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                row[f"{name}_{i}"] = x
        else:
            row[name] = v
    return row


def _json_safe(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def export(path: Path, fmt: str, types: list[str] | None = None) -> str:
    """The messages of a tlog as CSV or JSON text."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such tlog")
    if path.is_dir():
        raise ValueError(f"{path}: is a directory; expected a .tlog file")
    rows = [_flat(m, t) for t, m in read_tlog(path) if not types or m.get_type() in types]
    if fmt == "json":
        return json.dumps([{k: _json_safe(v) for k, v in r.items()} for r in rows], indent=0) + "\n"
    cols: dict[str, None] = {"timestamp": None, "mavpackettype": None}
    for r in rows:
        cols.update(dict.fromkeys(r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(cols), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def run_export(args: argparse.Namespace) -> int:
    text = export(args.file, "json" if args.json else "csv", args.type)
    if args.out:
        try:
            args.out.write_text(text)
        except OSError as exc:
            raise ValueError(f"--out {args.out}: cannot be written ({exc.strerror}); expected a writable file path") from None
    else:
        sys.stdout.write(text)
    return EXIT_OK


def run_dump(args: argparse.Namespace) -> int:
    from flightsw.tmtc import dialect
    dialect.register_with_mavutil()
    if not args.file.exists():
        raise FileNotFoundError(f"{args.file}: no such tlog")
    if args.file.is_dir():
        raise ValueError(f"{args.file}: is a directory; expected a .tlog file")
    for _ in read_tlog(args.file):     # refuse what is not a tlog before mavlogdump sees it
        pass
    argv = sys.argv
    sys.argv = ["mavlogdump.py", "--dialect", "adcs", *args.extra, str(args.file)]
    try:
        runpy.run_module("pymavlink.tools.mavlogdump", run_name="__main__")
    finally:
        sys.argv = argv
    return EXIT_OK


def run_watch(args: argparse.Namespace) -> int:
    seconds("--duration", args.duration, allow_inf=True)
    seconds("--period", args.period)
    seconds("--timeout", args.timeout)
    for f in args.fields:
        if "." not in f:
            raise ValueError(f"field {f!r}: expected MESSAGE.field or MESSAGE.field[i]")
    g = GroundLink(args.link or default_link(), args_key(args))
    latest: dict[str, object] = {}
    start = last_row = time.monotonic()
    heard = time.monotonic()
    rows = 0
    if not args.json:
        print("  ".join(f"{f:>22}" for f in ["time_s", *args.fields]))
    try:
        g.heartbeat()
        while time.monotonic() - start < args.duration:
            for m in g.poll(0.05):
                heard = time.monotonic()
                latest[m.get_type()] = m
            if time.monotonic() - heard > args.timeout:
                break
            if time.monotonic() - last_row >= args.period:
                last_row = time.monotonic()
                vals = {f: _field(latest, f) for f in args.fields}
                rows += 1
                if args.json:
                    print(json.dumps({"t_s": round(last_row - start, 3), **vals}), flush=True)
                else:
                    print("  ".join(f"{x!s:>22}" for x in [round(last_row - start, 1), *vals.values()]), flush=True)
    finally:
        g.close()
    return EXIT_OK if rows and g.received else EXIT_TIMEOUT


def _field(latest: dict, field: str):
    from tools.ground.gds_api import FlightTestApi
    m = latest.get(field.split(".", 1)[0])
    if m is None:
        return None
    try:
        v = FlightTestApi.value(m, field)
    except (AttributeError, IndexError, ValueError):
        return None
    return _json_safe(round(v, 6) if isinstance(v, float) else v)


def run_dialect(args: argparse.Namespace) -> int:
    from flightsw.tmtc import dialect, dialect_install as inst
    try:
        if args.install:
            inst.check_install()
            for path in inst.install():
                print(f"adcs tlm dialect: wrote {path}")
            print(f"adcs tlm dialect: wrote {inst.install_mode_map()} (pymavlink's custom mode map: "
                  "our mode names for MAV_TYPE_SPACECRAFT_ORBITER)")
            print("adcs tlm dialect: now MAVLINK_DIALECT=adcs, `mavlogdump.py --dialect adcs`, "
                  "`mavproxy.py --dialect adcs` load it, and MAVProxy names the modes (SAFE>, `mode NOMINAL`)")
        elif args.uninstall:
            removed = inst.uninstall()
            mode_map = inst.uninstall_mode_map()
            removed += [f"the ADCS entry of {mode_map}"] if mode_map else []
            print("\n".join(f"adcs tlm dialect: removed {p}" for p in removed) or "adcs tlm dialect: nothing installed")
        elif args.export is not None:
            xml = dialect.export(args.export)
            print(f"adcs tlm dialect: wrote {xml} and its includes; e.g. "
                  f"`mavgen.py --lang Python3 --wire-protocol 2.0 -o adcs {xml}` or MDEF={args.export} MAVLINK_DIALECT=adcs")
        else:
            print(f"xml {dialect.XML}\nmodule {dialect.build()}\n"
                  f"installed {(dialect.PYMAVLINK_DIALECTS / 'v20' / 'adcs.py').exists()}\n"
                  f"mode map {inst.mode_map_path()} {inst.mode_map_path().exists()}")
    except OSError as exc:
        raise ValueError(f"dialect: {exc.filename or ''} cannot be written ({exc.strerror or exc}); expected a writable "
                         "folder (a virtual environment you own)") from None
    return EXIT_OK
