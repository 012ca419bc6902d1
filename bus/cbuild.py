"""Build of the project's host C libraries (the tick engine, the plant's C twins): one gcc call.

``shared_library(name, sources, include_dirs)`` compiles ``sources`` with the C firmware's strict
flags (flightsw/wheel/c/build.py: ``-std=c99 -Wall -Wextra -Wconversion -Wshadow -pedantic
-Werror``), ``-O2 -ffp-contract=off`` (no fused multiply-add: a C twin of Python arithmetic must
round every operation as CPython does, IEEE 754 double each time) into
``<build root>/<key>/lib<name>.so``, the key hashing the sources, the flags and the compiler, so a
changed source builds a new library and a running process keeps its own. The build root is the
``build`` folder beside the first source, or the user cache when that folder is read-only.

No compiler, or a compile error: :class:`CBuildError` with one line saying what is missing; the
callers then keep their pure-Python path.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Sequence

WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wshadow", "-pedantic", "-Werror")
HOST_FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")


class CBuildError(RuntimeError):
    """A host C library cannot be built here (no compiler, a compile error)."""


def exported_layout(lib: ctypes.CDLL, name: str) -> list[int]:
    """The ``uint16_t name[]`` of ``name_len`` entries a C library exports: the struct sizes (and
    offsets) it was built with, for its Python wrapper to compare with its own before any call."""
    n = ctypes.c_uint16.in_dll(lib, f"{name}_len").value
    return list((ctypes.c_uint16 * n).in_dll(lib, name))


def compiler() -> str:
    """The host C compiler: $CC, else cc, else gcc."""
    for cc in (os.environ.get("CC"), "cc", "gcc"):
        if cc and shutil.which(cc):
            return cc
    raise CBuildError("no C compiler found (looked for $CC, cc, gcc): install gcc")


def build_root(folder: Path, cache_name: str = "c") -> Path:
    """``folder/build`` when it is writable, else the user cache's ``adcs-emulator/<cache_name>``."""
    root = Path(folder) / "build"
    try:
        root.mkdir(exist_ok=True)
        if os.access(root, os.W_OK):
            return root
    except OSError:
        pass
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "adcs-emulator" / cache_name
    cache.mkdir(parents=True, exist_ok=True)
    return cache


def shared_library(name: str, sources: Sequence[Path], headers: Sequence[Path] = (),
                   libs: Sequence[str] = ("-lm",)) -> Path:
    """``lib<name>.so`` of ``sources`` (``headers`` hashed too, their folders on the include path),
    built first when this source state has none yet."""
    cc = compiler()
    sources = [Path(s) for s in sources]
    headers = [Path(h) for h in headers]
    h = hashlib.sha256(" ".join((cc, *WARNINGS, *HOST_FLAGS, *libs)).encode())
    for path in (*sources, *headers):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    root = build_root(sources[0].parent)
    target = root / h.hexdigest()[:16] / f"lib{name}.so"
    if target.is_file():
        return target
    includes = [f"-I{d}" for d in sorted({str(p.parent) for p in (*sources, *headers)})]
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=root))
    try:
        out = tmp / target.name
        cmd = [cc, *WARNINGS, *HOST_FLAGS, *includes, *(str(s) for s in sources), "-o", str(out), *libs]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise CBuildError(f"{' '.join(cmd)}\n{done.stdout}{done.stderr}".strip())
        target.parent.mkdir(exist_ok=True)
        os.replace(out, target)       # atomic: a concurrent build gives the same bytes
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target
