"""`adcs plot FILE.tlog FIELD... --out PNG`: telemetry fields of a tlog against simulation time.

A field is MESSAGE.field or MESSAGE.field[i] (e.g. ADCS_WHEELS.speed_rpm[2], HEARTBEAT.custom_mode),
checked against the ADCS dialect before the tlog is read. The time axis is the message's
time_boot_ms (simulation time) where it has one, else the receive time since the first packet. One
panel per message type; the y axis carries the units the dialect XML gives the fields. A field with
named values (an enum in the dialect, and ``custom_mode``, which the dialect defines as ADCS_MODE)
gets a panel of its own: a step line on an integer axis labelled with the value names (SAFE,
NOMINAL, ...), not a float line.

Exit status: 0 drawn, 1 a field has no samples in the tlog (nothing drawn), 2 bad input (an unknown
message or field, a missing or malformed tlog).
"""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from tools.commands.parsers import command_parser
from tools.ground.station import read_tlog

EXIT_NO_DATA = 1
_FIELD = re.compile(r"^([A-Z0-9_]+)\.([a-z0-9_]+)(?:\[(\d+)\])?$")


def register(sub) -> None:
    p = command_parser(sub, "plot", "plot tlog fields to a PNG", __doc__)
    p.add_argument("file", type=Path)
    p.add_argument("fields", nargs="+")
    p.add_argument("--out", type=Path, required=True, help="PNG file")
    p.set_defaults(func=run)


def field_unit(field: str) -> str:
    """The unit the dialect gives ``field`` ('' when none); ValueError when the dialect has no such
    message, field or element."""
    from flightsw.tmtc import dialect
    mod = dialect.load()
    match = _FIELD.match(field)
    if match is None:
        raise ValueError(f"field {field!r}: expected MESSAGE.field or MESSAGE.field[i], e.g. ADCS_WHEELS.speed_rpm[0]")
    msg, name, index = match.groups()
    cls = getattr(mod, f"MAVLink_{msg.lower()}_message", None)
    if cls is None or getattr(cls, "msgname", None) != msg:
        raise ValueError(f"field {field!r}: no message {msg} in the ADCS dialect (adcs.xml + common.xml)")
    names = list(cls.fieldnames)
    if name not in names:
        raise ValueError(f"field {field!r}: {msg} has no field {name}; expected one of {', '.join(names)}")
    length = dict(zip(cls.ordered_fieldnames, cls.array_lengths)).get(name, 0)
    if index is not None and not length:
        raise ValueError(f"field {field!r}: {msg}.{name} is not an array; drop the [{index}]")
    if index is not None and int(index) >= length:
        raise ValueError(f"field {field!r}: {msg}.{name} has {length} elements (index 0..{length - 1})")
    return getattr(cls, "fieldunits_by_name", {}).get(name, "") or ""


#: Fields whose enum the dialect states in prose, not in the XML's enum attribute (adcs.xml: HEARTBEAT
#: custom_mode = ADCS_MODE; CURRENT_MODE likewise).
CUSTOM_MODE_ENUM = "ADCS_MODE"
FEW_POINTS = 30                 # fewer samples than this: mark each one (a lone step has no length)
ENUM_OF_FIELD = {("HEARTBEAT", "custom_mode"): CUSTOM_MODE_ENUM, ("CURRENT_MODE", "custom_mode"): CUSTOM_MODE_ENUM}


def field_enum(field: str) -> dict[int, str] | None:
    """The value names of ``field`` ({value: name} without the enum's prefix), or None for a field
    without named values (a bitmask enum is left numeric: its values combine)."""
    from flightsw.tmtc import dialect
    mod = dialect.load()
    msg, name, _index = _FIELD.match(field).groups()
    cls = getattr(mod, f"MAVLink_{msg.lower()}_message")
    enum = ENUM_OF_FIELD.get((msg, name)) or getattr(cls, "fieldenums_by_name", {}).get(name)
    entries = mod.enums.get(enum) if enum else None
    if not entries or enum.endswith("_FLAG"):
        return None
    prefix = enum + "_"
    return {int(v): e.name[len(prefix):] if e.name.startswith(prefix) else e.name
            for v, e in entries.items() if not e.name.endswith("_ENUM_END")}


def series(path: Path, fields: list[str]) -> dict[str, tuple[list[float], list[float]]]:
    """(times, values) of each field in the tlog."""
    from tools.ground.gds_api import FlightTestApi
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such tlog")
    for f in fields:
        field_unit(f)
    out: dict[str, tuple[list[float], list[float]]] = {f: ([], []) for f in fields}
    t0 = None
    last_boot_s = 0.0
    for t, m in read_tlog(path):
        t0 = t if t0 is None else t0
        boot = getattr(m, "time_boot_ms", None)
        if boot is not None:
            last_boot_s = boot / 1000.0
        x = last_boot_s if boot is not None or last_boot_s else t - t0
        for f in fields:
            if m.get_type() == f.split(".", 1)[0]:
                try:
                    out[f][1].append(float(FlightTestApi.value(m, f)))
                    out[f][0].append(x)
                except (AttributeError, IndexError, TypeError, ValueError):
                    raise ValueError(f"field {f!r}: not in {m.get_type()} ({', '.join(m.get_fieldnames())})") from None
    return out


def _enum_panel(ax, field: str, xy: tuple[list[float], list[float]], names: dict[int, str]) -> None:
    """A named-value field: a step line, one y tick per value named by the dialect."""
    ax.step(*xy, where="post", lw=1.5, marker="o" if len(xy[0]) < FEW_POINTS else None, ms=4)
    values = sorted(set(names) | {int(v) for v in xy[1]})
    ax.set_yticks(values, [names.get(v, str(v)) for v in values])
    ax.set_ylim(values[0] - 0.5, values[-1] + 0.5)
    ax.set_title(field, fontsize=9)
    ax.grid(alpha=0.3)


def run(args: argparse.Namespace) -> int:
    import sys

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = series(args.file, args.fields)
    empty = [f for f in args.fields if not data[f][0]]
    if empty:
        print(f"adcs plot: error: {args.file} has no samples of {', '.join(empty)}; nothing drawn "
              "(`adcs tlm export FILE --csv` lists what it holds)", file=sys.stderr)
        return EXIT_NO_DATA
    groups: dict[str, list[str]] = {}
    names = {f: field_enum(f) for f in args.fields}
    for f in args.fields:
        groups.setdefault(f if names[f] else f.split(".", 1)[0], []).append(f)
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 2.6 * len(groups)), sharex=True, squeeze=False)
    for ax, (msg, fs) in zip(axes[:, 0], groups.items()):
        if names[fs[0]]:
            _enum_panel(ax, fs[0], data[fs[0]], names[fs[0]])
            continue
        units = {f: field_unit(f) for f in fs}
        for f in fs:
            label = f.split(".", 1)[1] + (f" ({units[f]})" if units[f] else "")
            ax.plot(*data[f], label=label, lw=1)
        common = set(units.values())
        if len(common) == 1 and "" not in common:
            ax.set_ylabel(common.pop())
        ax.set_title(msg, fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("simulation time, s")
    fig.tight_layout()
    try:
        fig.savefig(args.out, dpi=110)
    except OSError as exc:
        raise ValueError(f"--out {args.out}: cannot be written ({exc.strerror}); expected a writable .png path") from None
    finally:
        plt.close(fig)
    print(f"adcs plot: {sum(len(v[0]) for v in data.values())} points to {args.out}")
    return 0
