"""The ADCS MAVLink dialect: ``adcs.xml`` (which includes common.xml) compiled by pymavlink's mavgen.

Where the generated module goes (never into site-packages behind the user's back):

- a source checkout (``pyproject.toml`` beside ``flightsw/``): its ignored ``out/mavlink/<tag>/``;
- an installed package (``pip install .``): the user's cache, ``$XDG_CACHE_HOME/adcs-emulator/
  mavlink/<tag>/`` (default ``~/.cache``), else a per-user temporary directory.

``<tag>`` hashes adcs.xml, the pymavlink version and its mavgen, so an upgrade regenerates. It is
built at first use (0.2 s) or ahead of time by ``python -m flightsw.tmtc.dialect``.

For the tools of the field (``adcs tlm dialect``):

- ``install()`` writes ``adcs.xml`` and the generated ``adcs.py`` into pymavlink's own
  ``dialects/v20/``, where ``mavutil.mavlink_connection(dialect="adcs")``, ``MAVLINK_DIALECT=adcs``,
  mavlogdump ``--dialect adcs`` and MAVProxy ``--dialect adcs`` look (pymavlink's ``set_dialect``
  imports ``pymavlink.dialects.v20.<name>``); ``uninstall()`` removes exactly those two files.
- ``install_mode_map()`` adds our mode names to ``~/.pymavlink/custom_mode_map.json``, pymavlink's
  own extension of its built-in per-vehicle-type mode tables (read once, when mavutil is imported;
  keyed by MAV_TYPE, so it names the modes of every MAV_TYPE_SPACECRAFT_ORBITER). With it
  ``mavutil.mode_string_v10`` names our HEARTBEAT's custom_mode, MAVProxy shows ``SAFE>`` in its
  prompt, says ``Mode NOMINAL`` and takes ``mode NOMINAL`` (MAV_CMD_DO_SET_MODE). Without it a
  stock MAVProxy shows ``Mode(1)``: pymavlink's tables (mavutil.AP_MAV_TYPE_MODE_MAP) know
  ArduPilot's vehicle types only, and MAVProxy 1.8.75 does not read AVAILABLE_MODES.
  ``uninstall_mode_map()`` removes our entry and nothing else.
- ``export(dir)`` writes ``dir/v1.0/adcs.xml`` with the installed pymavlink's development.xml,
  common.xml, standard.xml and minimal.xml beside it: mavgen resolves ``<include>`` relative to the including
  file, and pymavlink's on-the-fly generation reads ``$MDEF/v1.0/<dialect>.xml``.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import flightsw.tmtc  # noqa: F401  (MAVLINK20 before pymavlink)
import pymavlink
from pymavlink.generator import mavgen

XML = Path(__file__).with_name("adcs.xml")
NAME = "adcs"
INCLUDES = ("development.xml", "common.xml", "standard.xml", "minimal.xml")
PYMAVLINK_DIALECTS = Path(pymavlink.__file__).parent / "dialects"
_SOURCE_ROOT = Path(__file__).resolve().parents[2]
_module: ModuleType | None = None


def _version_tag() -> str:
    h = hashlib.sha256(XML.read_bytes())
    h.update(getattr(pymavlink, "__version__", "?").encode())
    h.update(Path(mavgen.__file__).read_bytes())
    return h.hexdigest()[:16]


def _is_source_checkout(root: Path) -> bool:
    return (root / "pyproject.toml").is_file() and (root / "flightsw" / "tmtc").is_dir()


def cache_bases(root: Path | None = None) -> list[Path]:
    """Candidate parents of the cache, in order: out/mavlink of a source checkout, the user cache,
    a per-user temporary directory."""
    root = _SOURCE_ROOT if root is None else root
    bases = [root / "out" / "mavlink"] if _is_source_checkout(root) else []
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    bases.append(Path(xdg) / "adcs-emulator" / "mavlink")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    bases.append(Path(tempfile.gettempdir()) / f"adcs-mavlink-{uid}")
    return bases


def cache_dir(root: Path | None = None) -> Path:
    """Where the generated module lives (see the module docstring)."""
    tag = _version_tag()
    for base in cache_bases(root):
        try:
            base.mkdir(parents=True, exist_ok=True)
            if os.access(base, os.W_OK):
                return base / tag
        except OSError:
            continue
    raise OSError("no writable directory for the generated MAVLink dialect")


def export(directory: Path) -> Path:
    """Write ``directory/v1.0/adcs.xml`` and the installed pymavlink's includes beside it; returns
    the path of adcs.xml (what plain mavgen or ``MDEF=directory`` need)."""
    d = Path(directory) / "v1.0"
    d.mkdir(parents=True, exist_ok=True)
    shutil.copy(XML, d / XML.name)
    for inc in INCLUDES:
        shutil.copy(PYMAVLINK_DIALECTS / "v20" / inc, d / inc)
    return d / XML.name


def build(target: Path | None = None) -> Path:
    """Generate the dialect module with mavgen; returns the path of ``adcs.py``. Atomic: the
    module is written in a scratch directory and renamed into place."""
    target = target or cache_dir()
    out = target / f"{NAME}.py"
    if out.exists():
        return out
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target) as scratch:
        xml = export(Path(scratch))
        opts = mavgen.Opts(str(Path(scratch) / NAME), wire_protocol="2.0", language="Python3", validate=False)
        with contextlib.redirect_stdout(io.StringIO()) as log, contextlib.redirect_stderr(log):
            ok = mavgen.mavgen(opts, [str(xml)])
        gen = Path(scratch) / f"{NAME}.py"
        if ok is False or not gen.exists():
            raise RuntimeError(f"mavgen failed on {XML}: {log.getvalue()[-2000:]}")
        os.replace(gen, out)
    return out


def install(dialects: Path | None = None) -> list[Path]:
    """Put ``adcs.xml`` and the generated ``adcs.py`` into pymavlink's ``dialects/v20`` (or the
    given dialects folder); returns the files written. Raises OSError when it is not writable."""
    v20 = (Path(dialects) if dialects is not None else PYMAVLINK_DIALECTS) / "v20"
    if not v20.is_dir():
        raise OSError(f"{v20}: not a pymavlink dialects folder")
    module = build()
    written = []
    for src, name in ((XML, f"{NAME}.xml"), (module, f"{NAME}.py")):
        tmp = v20 / f".{name}.tmp"
        shutil.copy(src, tmp)
        os.replace(tmp, v20 / name)
        written.append(v20 / name)
    return written


def uninstall(dialects: Path | None = None) -> list[Path]:
    """Remove what ``install`` wrote; returns the files removed."""
    v20 = (Path(dialects) if dialects is not None else PYMAVLINK_DIALECTS) / "v20"
    removed = []
    for name in (f"{NAME}.xml", f"{NAME}.py"):
        p = v20 / name
        if p.exists():
            p.unlink()
            removed.append(p)
    return removed


def _mode_map_key() -> str:
    return str(load().MAV_TYPE_SPACECRAFT_ORBITER)     # the type our HEARTBEAT sends (45)


def _our_mode_map() -> dict[str, str]:
    return {str(k): v for k, v in sorted(mode_names().items())}


def mode_map_path(home: Path | None = None) -> Path:
    """pymavlink's custom mode map: ``~/.pymavlink/custom_mode_map.json`` (mavutil reads ``~`` as $HOME)."""
    return (Path(home) if home is not None else Path.home()) / ".pymavlink" / "custom_mode_map.json"


def _read_mode_map(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text() or "{}")
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ValueError(f"{path}: not valid JSON; expected pymavlink's custom mode map "
                         '{"MAV_TYPE": {"custom_mode": "NAME"}} (fix or remove it)') from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object of MAV_TYPE -> {{custom_mode: name}}")
    return data


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def install_mode_map(home: Path | None = None) -> Path:
    """Write our mode names (the dialect's ADCS_MODE) under MAV_TYPE_SPACECRAFT_ORBITER into
    pymavlink's custom mode map, keeping every other entry; returns the file."""
    path = mode_map_path(home)
    data = _read_mode_map(path)
    data[_mode_map_key()] = _our_mode_map()
    _write_json(path, data)
    return path


def uninstall_mode_map(home: Path | None = None) -> Path | None:
    """Remove our entry from the custom mode map (the file too when nothing else is left); returns
    the file when something was removed. An entry for type 45 that is not ours is left alone."""
    path = mode_map_path(home)
    data = _read_mode_map(path)
    if data.get(_mode_map_key()) != _our_mode_map():
        return None
    del data[_mode_map_key()]
    if data:
        _write_json(path, data)
    else:
        path.unlink()
    return path


def load() -> ModuleType:
    """The generated dialect module (built on first use), imported under the name
    ``adcs_mavlink_dialect``."""
    global _module
    if _module is None:
        path = build()
        spec = importlib.util.spec_from_file_location("adcs_mavlink_dialect", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        sys.modules["adcs_mavlink_dialect"] = mod
        _module = mod
    return _module


def mode_names(mod: ModuleType | None = None) -> dict[int, str]:
    """HEARTBEAT.custom_mode -> mode name, from the dialect's ADCS_MODE enum."""
    mod = mod or load()
    return {v: e.name[len("ADCS_MODE_"):] for v, e in mod.enums["ADCS_MODE"].items()
            if e.name.startswith("ADCS_MODE_") and not e.name.endswith("_ENUM_END")}


def register_with_mavutil() -> ModuleType:
    """In this process: make ``mavutil.mavlink_connection(..., dialect="adcs")`` (and so
    mavlogdump's ``--dialect adcs``) find the generated module, and let
    ``mavutil.mode_string_v10`` name our modes for MAV_TYPE_SPACECRAFT_ORBITER."""
    mod = load()
    import pymavlink.dialects.v20 as v20
    from pymavlink import mavutil
    sys.modules["pymavlink.dialects.v20.adcs"] = mod
    v20.adcs = mod
    mavutil.AP_MAV_TYPE_MODE_MAP.setdefault(mod.MAV_TYPE_SPACECRAFT_ORBITER, mode_names(mod))
    return mod


if __name__ == "__main__":
    print(build())
