"""Scenario parameters addressed by path: ``section.key`` or one element ``section.key[i]``.

A path is resolved against a loaded scenario (tools/scenario.py), so only parameters the schema
really has can be named: the plain sections (``SCHEMA``), the device sections (their parameter
dataclasses plus the sensor extras) and ``[adcs]`` (the flight parameters ``AdcsApp.PARAMS``).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from typing import Any

from tools import scenario as scenario_mod

# chosen by the engine or the command line, not dispersed
RESERVED = {"scenario.seed": "the run's seed comes from the campaign seed",
            "scenario.duration_s": "use --duration or [campaign].duration_s",
            "scenario.name": "not a physical parameter", "scenario.kind": "not a physical parameter",
            "scenario.tick_s": "the lockstep tick is not a dispersion",
            "bus.interface": "not a physical parameter", "bus.channel": "not a physical parameter"}
_PATH = re.compile(r"^([a-z_]+)\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class Param:
    """A resolved parameter: where it lives, its type, its base value (a tuple for vectors)."""
    path: str                 # as written
    section: str
    key: str
    index: int | None         # element of a vector, or None
    kind: type                # float, int, bool, str (element type for vectors)
    length: int | None        # vector length, None for a scalar
    base: Any                 # base value of the whole parameter (scalar or tuple)

    @property
    def size(self) -> int | None:
        """Elements drawn: None for a scalar (or one element), else the vector length."""
        return None if self.index is not None else self.length

    def columns(self) -> list[str]:
        """Column names in runs.csv."""
        if self.length is None or self.index is not None:
            return [self.path]
        return [f"{self.path}[{i}]" for i in range(self.length)]

    def base_value(self) -> Any:
        """Base of what is drawn: one element, the vector, or the scalar."""
        return self.base[self.index] if self.index is not None else self.base


def start_epoch(scn: scenario_mod.Scenario) -> datetime:
    """The scenario's start: ``start_utc``, else the TLE epoch to the millisecond (as plant/world/orbit.py)."""
    from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2, parse_tle
    from plant.world.timescale import parse_utc
    world = scn["world"]
    if world["start_utc"]:
        return parse_utc(world["start_utc"], "start_utc")
    epoch = parse_tle(world["tle_line1"] or REFERENCE_TLE_LINE1, world["tle_line2"] or REFERENCE_TLE_LINE2).epoch_utc
    return epoch.replace(microsecond=0) + timedelta(milliseconds=round(epoch.microsecond / 1000))


def resolve(path: str, scn: scenario_mod.Scenario) -> Param:
    """The parameter at ``path`` in ``scn``; ValueError naming the path if the schema has no such thing."""
    m = _PATH.match(path) if isinstance(path, str) else None
    if m is None:
        raise ValueError(f"{path!r}: expected section.key or section.key[i]")
    section, key, index = m.group(1), m.group(2), None if m.group(3) is None else int(m.group(3))
    if f"{section}.{key}" in RESERVED:
        raise ValueError(f"{path}: not dispersible ({RESERVED[f'{section}.{key}']})")
    if section == "adcs":
        from flightsw.adcs.app import AdcsApp
        known = {p.name: p for p in AdcsApp.PARAMS}
        if key not in known:
            raise ValueError(f"{path}: no flight parameter {key} in [adcs]")
        kind, base, length = float, float(scn["adcs"].get(key, known[key].default)), None
    elif section in scenario_mod.SCHEMA:
        spec = scenario_mod.SCHEMA[section].get(key)
        if spec is None:
            raise ValueError(f"{path}: no key {key} in [{section}]; expected one of {', '.join(scenario_mod.SCHEMA[section])}")
        kind, base, length = spec[0], scn[section][key], None
        if section == "world" and key == "start_utc":
            kind, base = float, 0.0          # drawn as seconds after the base start (start_epoch)
        elif section == "world" and key.startswith("tle_"):
            raise ValueError(f"{path}: a TLE line is text; disperse onboard_tle.age_days and onboard_tle.drag_error "
                             "(the OBC's TLE against the truth's) or world.start_utc (seconds from the epoch)")
    elif section in scn.sections and "params" in scn[section]:
        params = scn.params(section)
        names = {f.name for f in dataclasses.fields(params)}
        if key in names:
            base = getattr(params, key)
        elif key in scn[section]:
            base = scn[section][key]
        else:
            raise ValueError(f"{path}: no key {key} in [{section}]; expected one of "
                             f"{', '.join([*names, *(k for k in scn[section] if k != 'params')])}")
        if dataclasses.is_dataclass(base) or (isinstance(base, tuple) and base and isinstance(base[0], tuple)):
            raise ValueError(f"{path}: a nested parameter; not dispersible")
        if isinstance(base, tuple):
            kind, length = type(base[0]) if base else float, len(base)
        else:
            kind, length = type(base), None
    else:
        raise ValueError(f"{path}: no section [{section}] in the scenario")
    if index is not None and (length is None or not 0 <= index < length):
        raise ValueError(f"{path}: [{index}] but {section}.{key} is "
                         + ("a scalar" if length is None else f"a vector of {length}"))
    return Param(path, section, key, index, kind, length, base)


def apply(overrides: dict[str, dict[str, Any]], p: Param, value: Any, scn: scenario_mod.Scenario) -> None:
    """Put a drawn ``value`` for ``p`` into scenario ``overrides`` ({section: {key: value}})."""
    section = overrides.setdefault(p.section, {})
    if p.section == "world" and p.key == "start_utc":
        try:
            when = start_epoch(scn) + timedelta(seconds=float(value))
        except OverflowError:
            raise ValueError(f"{p.path}: {float(value):g} s after the base start is outside the calendar "
                             "(years 1 .. 9999)") from None
        section[p.key] = when.astimezone(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")
    elif p.index is not None:
        vec = list(section.get(p.key, p.base))
        vec[p.index] = value
        section[p.key] = vec
    elif p.length is not None:
        section[p.key] = list(value)
    else:
        section[p.key] = value
