"""Build of the C wheel firmware: codec generated from bus/adcs.dbc, then compiled.

    python -m flightsw.wheel.c.build            the host library (make setup runs this)
    python -m flightsw.wheel.c.build --arm      also Cortex-M0 object files and their sizes

1. ``cantools generate_c_source --no-floating-point-numbers --node RWC_X`` writes adcs.h / adcs.c
   from the DBC (the one source of truth for frame layouts). The firmware uses axis X's codecs for
   every axis, so the build first checks that the Y and Z messages have X's layout and X's id + 1
   and + 2 (:func:`check_axis_layouts`).
2. gcc (or $CC) compiles rwc.c, adcs.c and rwc_host.c with ``-std=c99 -Wall -Wextra -Wconversion
   -Wshadow -pedantic -Werror`` into ``build/<key>/libwheelfw.so`` beside this file (or the user
   cache when the package folder is read-only), where the key hashes sources, DBC, flags and the
   cantools version: a changed source builds a new library, a running process keeps its own.

No compiler: :class:`FirmwareBuildError` naming what is missing; ``make setup`` only prints it (the
Python firmware needs none), ``[wheel] firmware = "c"`` refuses to run with it.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cantools

HERE = Path(__file__).resolve().parent
DBC = HERE.parents[2] / "bus" / "adcs.dbc"
SOURCES = ("rwc.c", "rwc.h", "rwc_host.c")
FIRMWARE_C = ("rwc.c", "adcs.c")         # what goes on the MCU (rwc_host.c is the wrapper's)
WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wshadow", "-pedantic", "-Werror")
HOST_FLAGS = ("-O2", "-fPIC", "-shared")
SANITIZE_FLAGS = ("-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                  "-fno-sanitize-recover=all")
ARM_CC = "arm-none-eabi-gcc"
ARM_FLAGS = ("-mcpu=cortex-m0", "-mthumb", "-Os", "-ffunction-sections", "-fdata-sections")
AXIS_FRAMES = ("RW_ENC", "RW_CMD", "RW_PWM", "RW_TLM", "HB_RWC")
LIB_NAME = "libwheelfw.so"


class FirmwareBuildError(RuntimeError):
    """The C firmware cannot be built here (no compiler, a compile error, a DBC it cannot serve)."""


def check_axis_layouts(dbc: Path = DBC) -> None:
    """Y and Z frames must be X's with id + 1 and + 2: the firmware serves all axes with X's codec."""
    db = cantools.database.load_file(str(dbc))
    for kind in AXIS_FRAMES:
        x = db.get_message_by_name(f"{kind}_X")
        layout_x = [(s.name, s.start, s.length, s.is_signed, s.minimum, s.maximum) for s in x.signals]
        for i, axis in enumerate("YZ", 1):
            m = db.get_message_by_name(f"{kind}_{axis}")
            layout = [(s.name, s.start, s.length, s.is_signed, s.minimum, s.maximum) for s in m.signals]
            if m.frame_id != x.frame_id + i or m.length != x.length or layout != layout_x:
                raise FirmwareBuildError(f"{dbc.name}: {m.name} must have the layout of {x.name} and id "
                                         f"0x{x.frame_id + i:03X}; the C firmware uses one codec for all axes")


def compiler() -> str:
    """The host C compiler: $CC, else cc, else gcc."""
    for cc in (os.environ.get("CC"), "cc", "gcc"):
        if cc and shutil.which(cc):
            return cc
    raise FirmwareBuildError('no C compiler found (looked for $CC, cc, gcc): install gcc, or run the '
                             'Python firmware ([wheel] firmware = "python")')


def generate(dst: Path, dbc: Path = DBC) -> None:
    """adcs.h and adcs.c in ``dst``, by cantools' own C generator (its command line)."""
    check_axis_layouts(dbc)
    cmd = [sys.executable, "-m", "cantools", "generate_c_source", "--no-floating-point-numbers",
           "--node", "RWC_X", "--database-name", "adcs", "-o", str(dst), str(dbc)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise FirmwareBuildError(f"cantools generate_c_source failed: {done.stderr.strip()}")


def _key(cc: str, flags: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    h.update(DBC.read_bytes())
    h.update(" ".join((cc, *flags, cantools.__version__)).encode())
    return h.hexdigest()[:16]


def _build_root() -> Path:
    root = HERE / "build"
    try:
        root.mkdir(exist_ok=True)
        if os.access(root, os.W_OK):
            return root
    except OSError:
        pass
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "adcs-emulator" / "wheelfw"
    cache.mkdir(parents=True, exist_ok=True)
    return cache


def _run(cmd: list[str]) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise FirmwareBuildError(f"{' '.join(cmd)}\n{done.stdout}{done.stderr}".strip())


def compile_sources(dst: Path, cc: str, flags: tuple[str, ...], output: Path, files: tuple[str, ...],
                    extra: tuple[str, ...] = ()) -> Path:
    """Generate the codec into ``dst`` and compile ``files`` (+ ``extra`` paths) to ``output``."""
    generate(dst)
    for name in SOURCES:
        shutil.copy2(HERE / name, dst / name)
    _run([cc, *WARNINGS, *flags, "-I", str(dst), *(str(dst / f) for f in files), *extra, "-o", str(output)])
    return output


def library(cc: str | None = None) -> Path:
    """The host shared library, built first if this source state has none yet."""
    cc = cc or compiler()
    root = _build_root()
    target = root / _key(cc, HOST_FLAGS) / LIB_NAME
    if target.is_file():
        return target
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=root))
    try:
        compile_sources(tmp, cc, HOST_FLAGS, tmp / LIB_NAME, ("rwc.c", "adcs.c", "rwc_host.c"))
        target.parent.mkdir(exist_ok=True)
        os.replace(tmp / LIB_NAME, target)       # atomic: a concurrent build gives the same bytes
        for name in ("adcs.h", "adcs.c"):        # the generated codec, for readers
            shutil.copy2(tmp / name, target.parent / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target


def arm_objects(dst: Path, cc: str = ARM_CC) -> dict[str, dict[str, int]]:
    """Cortex-M0 object files of the firmware in ``dst``; {file: {text, data, bss}} from ``size``."""
    if not shutil.which(cc):
        raise FirmwareBuildError(f"{cc} not found (apt-get install gcc-arm-none-eabi)")
    generate(dst)
    for name in SOURCES:
        shutil.copy2(HERE / name, dst / name)
    sizes = {}
    size_tool = cc.replace("gcc", "size")
    for name in FIRMWARE_C:
        obj = dst / name.replace(".c", ".o")
        _run([cc, *WARNINGS, *ARM_FLAGS, "-I", str(dst), "-c", str(dst / name), "-o", str(obj)])
        out = subprocess.run([size_tool, str(obj)], capture_output=True, text=True, check=True).stdout
        text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
        sizes[name] = {"text": text, "data": data, "bss": bss}
    return sizes


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m flightsw.wheel.c.build", description=__doc__.splitlines()[0])
    p.add_argument("--arm", action="store_true", help="also build Cortex-M0 objects and print their sizes")
    p.add_argument("--strict", action="store_true", help="exit 1 when the library cannot be built")
    args = p.parse_args(argv)
    try:
        print(f"wheel firmware (C): {library()}")
    except FirmwareBuildError as exc:
        print(f"wheel firmware (C) not built: {exc}", file=sys.stderr)
        return 1 if args.strict else 0
    if args.arm:
        with tempfile.TemporaryDirectory() as tmp:
            for name, s in arm_objects(Path(tmp)).items():
                print(f"{name}: text {s['text']} data {s['data']} bss {s['bss']} bytes (cortex-m0, -Os)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
