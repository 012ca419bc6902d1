"""Scenario files (TOML): every parameter of a run in one place, checked before anything runs.

A scenario is named (a file in tools/scenarios/) or given as a path. Unknown sections or keys,
missing required keys, wrong types and out-of-range values are refused with a message naming the
field, what it was and what was expected.

Sections are either described here (``SCHEMA``) or backed by a device's parameter dataclass
(``DEVICE_SECTIONS``): then the keys, types and defaults are the dataclass's fields, and its own
checks give the ranges, so a default lives in one place, next to the model it belongs to.
Sensor sections also take ``rate_hz`` (sampling rate on SYNC), ``enabled``, and ``fault`` with
``fault_at_s`` (a failing device from that time: plant/devices/sensor_fault.py).

The tick is not a scenario parameter: every part of a run reads bus/contract.py's ``TICK_S`` (the
DBC's SYNC cycle). A file that still sets ``[scenario] tick_s`` (older scenarios did) loads when
that value is the contract's tick and is refused in one line naming it otherwise
(``check_tick_s``); the value is checked, then dropped, never carried into the run.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bus.arbitration import TX_BACKLOG_FRAMES
from bus.contract import TICK_S, WHEEL_SPEED_LIMIT_RPM, WHEEL_TORQUE_LIMIT_UNM, check_tick_s
from bus.load import NOMINAL_BITRATE
from bus.nodes import AXES
from bus.secoc import DEFAULT_WINDOW as SECOC_DEFAULT_WINDOW, MAX_WINDOW as SECOC_MAX_WINDOW
from plant.world.tle_age import MAX_AGE_DAYS

SCENARIO_DIR = Path(__file__).with_name("scenarios")

# section -> key -> (type, minimum, maximum, default or REQUIRED); bounds inclusive, None = open
REQUIRED = object()
SCHEMA: dict[str, dict[str, tuple]] = {
    "scenario": {"name": (str, None, None, REQUIRED), "kind": (str, None, None, "wheel-step"), "seed": (int, 0, 2**63 - 1, 0),
                 "duration_s": (float, TICK_S, 1e7, REQUIRED),
                 "description": (str, None, None, "")},
    "bus": {"interface": (str, None, None, "lockstep"), "channel": (str, None, None, "adcs"),
            "bitrate": (int, 10_000, 1_000_000, NOMINAL_BITRATE),
            # the in-process bus models arbitration and bit time (bus/arbitration.py)
            "arbitration": (bool, None, None, True), "tx_backlog_frames": (int, 0, 64, TX_BACKLOG_FRAMES),
            # authenticated command frames (bus/secoc.py): off by default; the key as hex or a file of hex
            "secoc": (bool, None, None, False), "secoc_key": (str, None, None, ""),
            "secoc_key_file": (str, None, None, ""), "secoc_window": (int, 1, SECOC_MAX_WINDOW, SECOC_DEFAULT_WINDOW)},
    # what carries the 5 ms path: "python" (the reference) or "c" (the C twins, the tick engine:
    # docs/tick-engine.md); "" is "c" where it builds, else "python" (tools/composition/engine.py)
    "engine": {"kind": (str, None, None, "")},
    "analysis": {"steady_window_s": (float, 0.1, 100.0, 5.0), "settle_band_rpm": (float, 0.01, 100.0, 1.0)},
    "world": {"tle_line1": (str, None, None, None), "tle_line2": (str, None, None, None),
              "start_utc": (str, None, None, ""), "field_step_s": (float, 1.0, 600.0, 10.0),
              "dut1_s": (float, -1.0, 1.0, 0.0), "eclipse_threshold": (float, 0.0, 1.0, 0.5)},
    # the OBC's uploaded TLE against the truth's [world] one (plant/world/tle_age.py): fitted age_days
    # before the truth's epoch, its B* off by the fraction drag_error (the drag it mispredicts)
    "onboard_tle": {"age_days": (float, 0.0, MAX_AGE_DAYS, 0.0), "drag_error": (float, -0.9, 3.0, 0.0)},
}


def _device_sections() -> dict[str, tuple[type, dict[str, tuple]]]:
    """section -> (parameter dataclass, extra keys schema). Imported lazily: tools compose both sides."""
    from plant.devices.torquer import TorquerParams
    from plant.devices.wheel import WheelParams
    from plant.spacecraft import SpacecraftParams
    sensor_extra = {"rate_hz": (float, 0.1, 200.0, 10.0), "enabled": (bool, None, None, True),
                    "fault": (str, None, None, "none"), "fault_at_s": (float, 0.0, 1e7, 0.0)}
    # the wheel controllers' firmware, on the axes firmware_axes names (the Python reference on the others)
    # (firmware = "slcan": board_channels, the boards' serial ports, one per axis of firmware_axes, comma separated)
    wheel_extra = {"firmware": (str, None, None, "python"), "firmware_axes": (str, None, None, "XYZ"),
                   "board_channels": (str, None, None, "")}
    from plant.wheel_disturbances import WheelDisturbanceConfig
    sections = {"wheel": (WheelParams, wheel_extra), "spacecraft": (SpacecraftParams, {}), "torquer": (TorquerParams, {}),
                "wheel_disturbances": (WheelDisturbanceConfig, {})}   # imbalance, ripple (all off by default)
    for name, module, cls in (("magnetometer", "plant.devices.magnetometer", "MagnetometerParams"),
                              ("css", "plant.devices.css", "CssParams"),
                              ("fss", "plant.devices.fss", "FssParams"),
                              ("star_tracker", "plant.devices.star_tracker", "StarTrackerParams")):
        mod = __import__(module, fromlist=[cls])
        sections[name] = (getattr(mod, cls), dict(sensor_extra, rate_hz=(float, 0.1, 200.0,
                                                                           2.0 if name == "star_tracker" else 10.0)))
    return sections


def board_channels(text: str) -> list[str]:
    """[wheel] board_channels as its serial ports, in the order of firmware_axes."""
    return [c.strip() for c in text.split(",") if c.strip()]


def _device_section(where: str, given: dict[str, Any], cls: type, extra: dict[str, tuple]) -> dict[str, Any]:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(given) - set(fields) - set(extra))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; expected {', '.join([*fields, *extra])}")
    out = {k: _check(f"{where}.{k}", given[k], spec) if k in given else spec[3] for k, spec in extra.items()}
    if out.get("firmware", "python") not in FIRMWARES:
        raise ValueError(f"{where}.firmware: {out['firmware']!r}, expected one of {', '.join(FIRMWARES)}")
    axes = out.get("firmware_axes", "XYZ")
    if not axes or set(axes) - set(AXES) or len(set(axes)) != len(axes):
        raise ValueError(f"{where}.firmware_axes: {axes!r}, expected some of X, Y, Z once each (\"XYZ\", \"X\", \"YZ\")")
    channels = board_channels(out.get("board_channels", ""))
    if out.get("firmware") == "slcan" and len(channels) != len(axes):
        raise ValueError(f"{where}.board_channels: {out['board_channels']!r}, expected one serial port per axis of "
                         f"firmware_axes {axes!r}, comma separated (\"/dev/ttyUSB0@921600\", \"socket://host:port\")")
    if out.get("fault", "none") not in SENSOR_FAULTS:
        raise ValueError(f"{where}.fault: {out['fault']!r}, expected one of {', '.join(SENSOR_FAULTS)}")
    kwargs = {}
    for name, f in fields.items():
        if name not in given:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        value = given[name]
        if isinstance(default, tuple):
            if not isinstance(value, list) or len(value) != len(default):
                raise ValueError(f"{where}.{name}: expected a list of {len(default)} values, got {value!r}")
            value = tuple(_check(f"{where}.{name}[{i}]", v, (type(d), None, None, d)) for i, (v, d) in enumerate(zip(value, default)))
        elif not dataclasses.is_dataclass(default):
            value = _check(f"{where}.{name}", value, (type(default), None, None, default))
        kwargs[name] = value
    try:
        out["params"] = cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None
    return out


TIMELINE_SCHEMA = {"t_s": (float, 0.0, 1e7, REQUIRED), "axis": (str, None, None, REQUIRED),
                   "mode": (str, None, None, REQUIRED), "value": (float, -1e4, 1e4, 0.0)}
KINDS = ("wheel-step", "plant", "mission")   # wheels on a test stand; the plant alone; flight software + plant
WINDOW_SCHEMA = {"mode": (str, None, None, REQUIRED), "start_s": (float, 0.0, 1e7, REQUIRED),
                 "end_s": (float, 0.0, 1e7, REQUIRED), "approach_s": (float, 0.0, 3600.0, 0.0),
                 "fmc_factor": (float, 1.0, 20.0, 4.0), "roll_deg": (float, -30.0, 30.0, 0.0),
                 "lat_deg": (float, -90.0, 90.0, 0.0), "lon_deg": (float, -180.0, 180.0, 0.0),
                 "alt_m": (float, -500.0, 9000.0, 0.0)}
SENSOR_FAULTS = ("none", "stuck", "nan")       # plant/devices/sensor_fault.py
ENGINES = ("python", "c")                      # [engine] kind
FIRMWARES = ("python", "c", "qemu", "slcan")   # [wheel] firmware: flightsw/wheel/, flightsw/wheel/c/ in process,
                                               # its board build under QEMU or a real board on a serial port
                                               # (tools/composition/wheel_firmware.py)
# |value| limits: full duty, and the wheel command limits of bus/contract.py in rpm and N m
MODE_LIMITS = {"idle": 0.0, "duty": 1.0, "speed": float(WHEEL_SPEED_LIMIT_RPM), "torque": WHEEL_TORQUE_LIMIT_UNM / 1e6}


@dataclass
class Scenario:
    path: Path
    sections: dict[str, dict[str, Any]]
    timeline: list[dict[str, Any]] = field(default_factory=list)
    windows: list[dict[str, Any]] = field(default_factory=list)
    # what the flight software assumes where it differs from the plant's truth: "inertia_kg_m2",
    # "max_dipole_am2", "star_tracker_boresight_sbc" (a Monte Carlo run keeps the nominal model, or
    # a calibrated one, while the plant is dispersed: tools/campaigns/campaign.py); the truth otherwise
    flight_model: dict[str, Any] = field(default_factory=dict)
    secoc: Any = None               # bus/secoc.py SecOcConfig when [bus] secoc = true, else None

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    def params(self, section: str):
        """The parameter dataclass of a device section (defaults where the file is silent)."""
        return self.sections[section]["params"]

    @property
    def name(self) -> str:
        return self.sections["scenario"]["name"]

    @property
    def n_ticks(self) -> int:
        """Ticks of bus/contract.py's TICK_S in ``duration_s``."""
        return int(round(self.sections["scenario"]["duration_s"] / TICK_S))


def _check(where: str, value: Any, spec: tuple) -> Any:
    typ, lo, hi, _default = spec
    if typ is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, typ) or (isinstance(value, bool) and typ is not bool):
        raise ValueError(f"{where}: expected {typ.__name__}, got {type(value).__name__} {value!r}")
    if typ is float and not math.isfinite(value):
        raise ValueError(f"{where}: must be a finite number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ValueError(f"{where}: {value!r} is out of range, expected {lo} .. {hi}")
    return value


def _section(where: str, given: dict[str, Any], schema: dict[str, tuple]) -> dict[str, Any]:
    unknown = sorted(set(given) - set(schema))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; expected {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        if key in given:
            out[key] = _check(f"{where}.{key}", given[key], spec)
        elif spec[3] is REQUIRED:
            raise ValueError(f"{where}.{key}: missing (required)")
        else:
            out[key] = spec[3]
    return out


def _check_start_utc(where: str, text: str) -> None:
    """An ISO 8601 UTC date-time, as both sides parse it (the plant's timescale, the OBC's clock)."""
    from datetime import datetime
    from plant.world.timescale import parse_utc
    try:
        parse_utc(text, where)
        datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(f"{where}: {text!r} is not an ISO 8601 date-time; expected e.g. "
                         "\"2014-08-01T03:01:16Z\"") from None


def resolve(name_or_path: str) -> Path:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise FileNotFoundError(f"scenario file not found: {path}")
        return path
    candidate = SCENARIO_DIR / f"{name_or_path}.toml"
    if not candidate.is_file():
        known = ", ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))
        raise FileNotFoundError(f"no scenario named {name_or_path!r}; known: {known}, or give a .toml path")
    return candidate


def load(name_or_path: str, overrides: dict[str, dict[str, Any]] | None = None) -> Scenario:
    """Read and check a scenario; ``overrides`` ({section: {key: value}}) are checked the same way
    (section ``window.N`` changes the N-th [[window]] table, from 1)."""
    path = resolve(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file (byte 0x{exc.object[exc.start]:02x} at offset {exc.start} is "
                         "not UTF-8); expected a TOML scenario") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    key_in_file = isinstance(raw.get("bus"), dict) and bool(raw["bus"].get("secoc_key"))   # before overrides
    for section, values in (overrides or {}).items():
        if section.startswith("window."):             # "window.2": the second [[window]] table
            windows_raw = raw.get("window", [])
            index = section.partition(".")[2]
            if not index.isdigit() or not 1 <= int(index) <= len(windows_raw):
                raise ValueError(f"{path.name}: override {section!r}: expected window.1 .. "
                                 f"window.{len(windows_raw)} (the scenario's [[window]] tables)")
            windows_raw[int(index) - 1].update(values)
            continue
        raw.setdefault(section, {}).update(values)
    timeline = raw.pop("timeline", [])
    windows = raw.pop("window", [])
    adcs = raw.pop("adcs", {})
    if not isinstance(adcs, dict) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             for v in adcs.values()):
        raise ValueError(f"{path.name} [adcs]: expected a table of numeric flight parameters")
    devices = _device_sections()
    unknown = sorted(set(raw) - set(SCHEMA) - set(devices))
    if unknown:
        raise ValueError(f"{path}: unknown section(s) {', '.join(unknown)}; "
                         f"expected {', '.join([*SCHEMA, *devices])}, timeline")
    for name, value in raw.items():
        if not isinstance(value, dict):
            raise ValueError(f"{path.name} [{name}]: expected a table, got {type(value).__name__}")
    if "tick_s" in raw.get("scenario", {}):          # an older file's tick: checked, not carried (docstring)
        check_tick_s(raw["scenario"].pop("tick_s"), f"{path.name} [scenario].tick_s")
    sections = {name: _section(f"{path.name} [{name}]", raw.get(name, {}), schema)
                for name, schema in SCHEMA.items()}
    if sections["scenario"]["kind"] not in KINDS:
        raise ValueError(f"{path.name} [scenario].kind: {sections['scenario']['kind']!r}, "
                         f"expected one of {', '.join(KINDS)}")
    if sections["engine"]["kind"] not in ("", *ENGINES):
        raise ValueError(f"{path.name} [engine].kind: {sections['engine']['kind']!r}, expected one of "
                         f"{', '.join(ENGINES)}")
    for name, (cls, extra) in devices.items():
        sections[name] = _device_section(f"{path.name} [{name}]", raw.get(name, {}), cls, extra)
    world = sections["world"]
    if (world["tle_line1"] is None) != (world["tle_line2"] is None):
        raise ValueError(f"{path.name} [world]: give both tle_line1 and tle_line2, or neither")
    if world["start_utc"]:
        _check_start_utc(f"{path.name} [world].start_utc", world["start_utc"])
    if world["tle_line1"] is not None:
        from plant.world.tle import parse_tle
        try:
            parse_tle(world["tle_line1"], world["tle_line2"])
        except ValueError as exc:
            raise ValueError(f"{path.name} [world]: {exc}") from None
    if not isinstance(timeline, list):
        raise ValueError(f"{path.name} timeline: expected an array of tables [[timeline]]")
    checked = []
    for i, entry in enumerate(timeline):
        where = f"{path.name} timeline[{i}]"
        e = _section(where, entry, TIMELINE_SCHEMA)
        if e["axis"] not in AXES:
            raise ValueError(f"{where}.axis: {e['axis']!r}, expected one of {', '.join(AXES)}")
        if e["mode"] not in MODE_LIMITS:
            raise ValueError(f"{where}.mode: {e['mode']!r}, expected one of {', '.join(MODE_LIMITS)}")
        if abs(e["value"]) > MODE_LIMITS[e["mode"]]:
            raise ValueError(f"{where}.value: {e['value']} is out of range for mode {e['mode']}, "
                             f"expected |value| <= {MODE_LIMITS[e['mode']]}")
        checked.append(e)
    checked_windows = []
    for i, entry in enumerate(windows if isinstance(windows, list) else [None]):
        where = f"{path.name} window[{i}]"
        if not isinstance(entry, dict):
            raise ValueError(f"{path.name} window: expected an array of tables [[window]]")
        w = _section(where, entry, WINDOW_SCHEMA)
        if w["mode"] not in ("IMAGING", "TARGET"):
            raise ValueError(f"{where}.mode: {w['mode']!r}, expected IMAGING or TARGET")
        if not w["start_s"] + w["approach_s"] < w["end_s"]:
            raise ValueError(f"{where}: start_s + approach_s must be before end_s")
        checked_windows.append(w)
    sections["adcs"] = dict(adcs)
    return Scenario(path, sections, checked, checked_windows, secoc=_secoc(path, sections, key_in_file))


def _secoc(path: Path, sections: dict[str, dict[str, Any]], key_in_file: bool = False):
    """[bus] secoc: the key (exactly one of secoc_key, secoc_key_file: relative to the scenario's
    folder) and window as a bus/secoc.py SecOcConfig; None when off. A key written in the scenario
    file (``key_in_file``) makes it a key file: owner-only, as a secoc_key_file (bus/keyfile.py)."""
    from bus.keyfile import check_private
    from bus.secoc import SecOcConfig, load_key_file, parse_key_hex
    bus = sections["bus"]
    if not bus["secoc"]:
        return None
    where = f"{path.name} [bus]"
    if bool(bus["secoc_key"]) == bool(bus["secoc_key_file"]):
        raise ValueError(f"{where}: secoc = true needs exactly one of secoc_key (hex) and secoc_key_file, "
                         f"got {'both' if bus['secoc_key'] else 'neither'}")
    if sections["wheel"]["firmware"] in ("c", "qemu", "slcan"):
        from flightsw.wheel.c import C_FIRMWARE_NO_SECOC
        refusal = C_FIRMWARE_NO_SECOC.replace('firmware = "c"', f'firmware = "{sections["wheel"]["firmware"]}"', 1)
        raise ValueError(f"{path.name}: {refusal}")
    if bus["secoc_key"]:
        key = parse_key_hex(bus["secoc_key"], f"{where}.secoc_key")
        if key_in_file:
            check_private(path, f"{where}.secoc_key: written in the scenario file")
    else:
        key_path = Path(bus["secoc_key_file"]).expanduser()
        key = load_key_file(key_path if key_path.is_absolute() else path.parent / key_path, f"{where}.secoc_key_file")
    return SecOcConfig(key, bus["secoc_window"])
