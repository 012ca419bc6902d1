"""``adcs tlm dialect --install / --uninstall``: the ADCS dialect in pymavlink's own folder and our
mode names in pymavlink's custom mode map, touching nothing the tool did not write.

- ``install()`` writes ``adcs.xml`` and the generated ``adcs.py`` into pymavlink's ``dialects/v20/``,
  where ``mavutil.mavlink_connection(dialect="adcs")``, ``MAVLINK_DIALECT=adcs``, mavlogdump
  ``--dialect adcs`` and MAVProxy ``--dialect adcs`` look (pymavlink's ``set_dialect`` imports
  ``pymavlink.dialects.v20.<name>``).
- ``install_mode_map()`` adds our mode names under MAV_TYPE_SPACECRAFT_ORBITER (45) to
  ``~/.pymavlink/custom_mode_map.json``, pymavlink's extension of its per-vehicle-type mode tables
  (read once, when mavutil is imported), keeping every other entry. With it
  ``mavutil.mode_string_v10`` names our HEARTBEAT's custom_mode and MAVProxy shows ``SAFE>``, says
  ``Mode NOMINAL`` and takes ``mode NOMINAL``; without it a stock MAVProxy shows ``Mode(1)``
  (pymavlink's tables know ArduPilot's vehicle types only; MAVProxy 1.8.75 does not read AVAILABLE_MODES).

What is ours: a marker beside what was written (``dialects/v20/.adcs-emulator-install.json``: the
SHA-256 of each file written; ``~/.pymavlink/.adcs-emulator-mode-map.json``: the entry written and
whether the file was created). An install refuses (ValueError, nothing written) when a file or a
type-45 entry is there that the marker does not name with its current content: someone else's, or
ours edited since. An uninstall removes only what the marker names with unchanged content. Every
write goes to a fresh randomly named file created exclusively in the same folder (so a planted
symlink is never written through) and is renamed into place; a symlink where a file or the marker
should be is never followed: it is someone else's.
"""
from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
from pathlib import Path

from flightsw.tmtc import dialect

INSTALL_MARKER = ".adcs-emulator-install.json"
MODE_MAP_MARKER = ".adcs-emulator-mode-map.json"
MAX_MARKER_BYTES = 65536


def _regular_bytes(path: Path, limit: int | None = None) -> bytes | None:
    """The content of ``path`` if it is a regular file (never through a symlink), else None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or (limit is not None and st.st_size > limit):
            return None
        with os.fdopen(os.dup(fd), "rb") as f:
            return f.read()
    finally:
        os.close(fd)


def _digest(path: Path) -> str | None:
    data = _regular_bytes(path)
    return None if data is None else hashlib.sha256(data).hexdigest()


def _write_atomic(path: Path, data: bytes, mode: int = 0o644) -> None:
    """``data`` into ``path`` by a fresh exclusive temporary file in its folder and a rename."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_marker(path: Path) -> dict:
    data = _regular_bytes(path, MAX_MARKER_BYTES)
    try:
        marker = json.loads(data) if data else {}
    except (ValueError, UnicodeDecodeError):
        return {}
    return marker if isinstance(marker, dict) else {}


def _write_marker(path: Path, marker: dict) -> None:
    if marker:
        _write_atomic(path, (json.dumps(marker, indent=1, sort_keys=True) + "\n").encode())
    elif os.path.lexists(path) and not path.is_symlink():
        path.unlink()


# ---------------------------------------------------------------------- dialect files
def _v20(dialects: Path | None) -> Path:
    return (Path(dialects) if dialects is not None else dialect.PYMAVLINK_DIALECTS) / "v20"


def _sources() -> dict[str, Path]:
    return {f"{dialect.NAME}.xml": dialect.XML, f"{dialect.NAME}.py": dialect.build()}


def _not_ours(path: Path, recorded: str | None) -> bool:
    return os.path.lexists(path) and (path.is_symlink() or _digest(path) != recorded)


def check_install(dialects: Path | None = None, home: Path | None = None) -> None:
    """ValueError when ``install`` or ``install_mode_map`` would refuse (so nothing is written)."""
    _check_files(_v20(dialects))
    _check_mode_map(mode_map_path(home))


def _check_files(v20: Path) -> None:
    marker = _read_marker(v20 / INSTALL_MARKER)
    for name in (f"{dialect.NAME}.xml", f"{dialect.NAME}.py"):
        if _not_ours(v20 / name, marker.get(name)):
            raise ValueError(f"{v20 / name}: there already, and not written by `adcs tlm dialect --install` (or "
                             "changed since); expected no file of that name (move it aside to install ours)")


def install(dialects: Path | None = None) -> list[Path]:
    """Put ``adcs.xml`` and the generated ``adcs.py`` into pymavlink's ``dialects/v20`` (or the
    given dialects folder); returns the files written. ValueError (nothing written) when one is
    there that we did not write; OSError when the folder is not writable."""
    v20 = _v20(dialects)
    if not v20.is_dir():
        raise OSError(f"{v20}: not a pymavlink dialects folder")
    _check_files(v20)
    marker_path = v20 / INSTALL_MARKER
    marker = _read_marker(marker_path)
    sources = _sources()
    written = []
    for name, src in sources.items():
        data = src.read_bytes()
        _write_atomic(v20 / name, data)
        marker[name] = hashlib.sha256(data).hexdigest()
        _write_marker(marker_path, marker)
        written.append(v20 / name)
    return written


def uninstall(dialects: Path | None = None) -> list[Path]:
    """Remove the files ``install`` wrote, if unchanged since; returns the files removed."""
    v20 = _v20(dialects)
    marker_path = v20 / INSTALL_MARKER
    marker = _read_marker(marker_path)
    removed = []
    for name in (f"{dialect.NAME}.xml", f"{dialect.NAME}.py"):
        p = v20 / name
        if name in marker and os.path.lexists(p) and not _not_ours(p, marker[name]):
            p.unlink()
            removed.append(p)
        marker.pop(name, None)
    if os.path.lexists(marker_path):
        _write_marker(marker_path, marker)
    return removed


# ---------------------------------------------------------------------- the custom mode map
def _mode_map_key() -> str:
    return str(dialect.load().MAV_TYPE_SPACECRAFT_ORBITER)     # the type our HEARTBEAT sends (45)


def _our_mode_map() -> dict[str, str]:
    return {str(k): v for k, v in sorted(dialect.mode_names().items())}


def mode_map_path(home: Path | None = None) -> Path:
    """pymavlink's custom mode map: ``~/.pymavlink/custom_mode_map.json`` (mavutil reads ``~`` as $HOME)."""
    return (Path(home) if home is not None else Path.home()) / ".pymavlink" / "custom_mode_map.json"


def _read_mode_map(path: Path) -> dict:
    if path.is_symlink():
        raise ValueError(f"{path}: a symbolic link; expected pymavlink's custom mode map as a regular file "
                         "(not followed)")
    if not path.exists():
        return {}
    data = _regular_bytes(path)
    if data is None:
        raise ValueError(f"{path}: not a regular file; expected pymavlink's custom mode map")
    try:
        table = json.loads(data.decode() or "{}")
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ValueError(f"{path}: not valid JSON; expected pymavlink's custom mode map "
                         '{"MAV_TYPE": {"custom_mode": "NAME"}} (fix or remove it)') from None
    if not isinstance(table, dict):
        raise ValueError(f"{path}: expected a JSON object of MAV_TYPE -> {{custom_mode: name}}")
    return table


def _write_mode_map(path: Path, table: dict) -> None:
    _write_atomic(path, (json.dumps(table, indent=1, sort_keys=True) + "\n").encode())


def _check_mode_map(path: Path) -> dict:
    """The mode map's table; ValueError when our type has an entry we did not write."""
    table = _read_mode_map(path)
    key = _mode_map_key()
    if key in table and table[key] != _read_marker(path.with_name(MODE_MAP_MARKER)).get("entry"):
        raise ValueError(f"{path}: MAV_TYPE {key} already has an entry not written by `adcs tlm dialect "
                         f"--install` ({json.dumps(table[key])}); expected none (kept as it is: remove it to "
                         "install ours)")
    return table


def install_mode_map(home: Path | None = None) -> Path:
    """Write our mode names under MAV_TYPE_SPACECRAFT_ORBITER into pymavlink's custom mode map,
    keeping every other entry; returns the file. ValueError (nothing written) when that type has an
    entry we did not write."""
    path = mode_map_path(home)
    marker_path = path.with_name(MODE_MAP_MARKER)
    table = _check_mode_map(path)
    marker = _read_marker(marker_path)
    ours = _our_mode_map()
    path.parent.mkdir(parents=True, exist_ok=True)
    marker = {"entry": ours, "created_file": marker.get("created_file", not path.exists())}
    table[_mode_map_key()] = ours
    _write_marker(marker_path, marker)
    _write_mode_map(path, table)
    return path


def uninstall_mode_map(home: Path | None = None) -> Path | None:
    """Remove the entry ``install_mode_map`` wrote, if unchanged (the file too when we created it
    and nothing else is left); returns the file when something was removed."""
    path = mode_map_path(home)
    marker_path = path.with_name(MODE_MAP_MARKER)
    marker = _read_marker(marker_path)
    if not marker:
        return None
    table = _read_mode_map(path)
    key = _mode_map_key()
    removed = key in table and table[key] == marker.get("entry")
    if removed:
        del table[key]
        if table or not marker.get("created_file"):
            _write_mode_map(path, table)
        else:
            path.unlink()
    _write_marker(marker_path, {})
    return path if removed else None
