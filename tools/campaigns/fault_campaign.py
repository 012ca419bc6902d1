"""The fault campaign of `adcs faults` (tools/commands/faults_cmd.py): the default list of faults and
the checks of a campaign file's ``[[fault]]`` entries, each refused with the entry and field named
before any run starts. The kinds and their keys are documented in docs/faults.md."""
from __future__ import annotations

import functools
import tomllib
from pathlib import Path

from bus.catalogue import default_catalogue
from bus.checks import is_finite_real
from bus.fault_injector import KINDS
from plant.devices.sensor_fault import SensorFaultParams
from tools import scenario
from tools.composition.plant_system import SENSOR_FRAMES

SENSOR_SECTIONS = tuple(SENSOR_FRAMES)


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
        if not is_finite_real(f.get("probability"), 0.0, 1.0) or not _integer(f.get("hold", 8), 1, 1000):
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
    if kind in ("silence", "sensor") and not is_finite_real(f.get("at_s", 0.0), 0.0, 1e7):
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
