"""The ADCS MAVLink dialect: ``adcs.xml`` (which includes common.xml) compiled by pymavlink's mavgen.

Where the generated module goes (never into site-packages behind the user's back):

- a source checkout (``pyproject.toml`` beside ``flightsw/``): its ignored ``out/mavlink/<tag>/``;
- an installed package (``pip install .``): the user's cache, ``$XDG_CACHE_HOME/adcs-emulator/
  mavlink/<tag>/`` (default ``~/.cache``), else a per-user temporary directory.

``<tag>`` hashes adcs.xml, the pymavlink version and its mavgen, so an upgrade regenerates. It is
built at first use (0.2 s) or ahead of time by ``python -m flightsw.tmtc.dialect``.

For the tools of the field (``adcs tlm dialect``; installing into pymavlink and its custom mode
map: flightsw/tmtc/dialect_install.py):

- ``export(dir)`` writes ``dir/v1.0/adcs.xml`` with the installed pymavlink's development.xml,
  common.xml, standard.xml and minimal.xml beside it: mavgen resolves ``<include>`` relative to the including
  file, and pymavlink's on-the-fly generation reads ``$MDEF/v1.0/<dialect>.xml``.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import io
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
