"""Build of the C wheel firmware: codec generated from bus/adcs.dbc, then compiled.

    python -m flightsw.wheel.c.build            the host library (make setup runs this)
    python -m flightsw.wheel.c.build --arm      also Cortex-M0 object files and their sizes
    python -m flightsw.wheel.c.build --board    also the board images (QEMU mps2-an385) and their map sizes

1. ``cantools generate_c_source --no-floating-point-numbers --node RWC_X`` writes adcs.h / adcs.c
   from the DBC (the one source of truth for frame layouts). The firmware uses axis X's codecs for
   every axis, so the build first checks that the Y and Z messages have X's layout and X's id + 1
   and + 2 (:func:`check_axis_layouts`). :func:`contract_header` writes contract.h beside them:
   every integer of bus/contract.py (tick, periods, heartbeat states, PWM full scale, all read from
   the DBC) as ``CONTRACT_<NAME>``, and the controller's timeouts in ticks as flightsw/wheel/
   controller.py derives them, so rwc.c writes none of these numbers itself.
2. gcc (or $CC) compiles rwc.c, adcs.c and rwc_host.c with ``-std=c99 -Wall -Wextra -Wconversion
   -Wshadow -pedantic -Werror`` into ``build/<key>/libwheelfw.so`` beside this file (or the user
   cache when the package folder is read-only), where the key hashes sources, DBC, flags and the
   cantools version: a changed source builds a new library, a running process keeps its own.

3. The board (``board/``, docs/processor-in-the-loop.md): start-up, CMSDK UART driver, SLCAN lines
   and the main loop around the same rwc.c, linked by arm-none-eabi-gcc for the Cortex-M0's
   instruction set with no start files (``-nostdlib``; newlib's ``memset``, the one C library function
   rwc.c calls, and libgcc for the 64-bit divisions) into one
   ``rwc_board_<axis>.elf`` per axis and its ``.map`` (:func:`board_image`, :func:`map_sizes`).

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

from bus import contract
from bus import cbuild
from bus.cbuild import WARNINGS, build_root
from bus.nodes import AXES
from flightsw.wheel import controller

HERE = Path(__file__).resolve().parent
DBC = HERE.parents[2] / "bus" / "adcs.dbc"
SOURCES = ("rwc.c", "rwc.h", "rwc_host.c")
FIRMWARE_C = ("rwc.c", "adcs.c")         # what goes on the MCU (rwc_host.c is the wrapper's)
HOST_FLAGS = ("-O2", "-fPIC", "-shared")
SANITIZE_FLAGS = ("-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                  "-fno-sanitize-recover=all")
ARM_CC = "arm-none-eabi-gcc"
ARM_FLAGS = ("-mcpu=cortex-m0", "-mthumb", "-Os", "-ffunction-sections", "-fdata-sections")
AXIS_FRAMES = ("RW_ENC", "RW_CMD", "RW_PWM", "RW_TLM", "HB_RWC")
LIB_NAME = "libwheelfw.so"
CONTRACT_H = "contract.h"
BOARD = HERE / "board"
BOARD_C = ("startup.c", "uart_cmsdk.c", "slcan.c", "main.c")
BOARD_FILES = (*BOARD_C, "board.h", "slcan.h", "mps2_an385.ld")
BOARD_LINK = ("-nostdlib", "-Wl,--gc-sections", "-T")
# the wheel controller's own timing, in ticks, that the C firmware takes from the Python firmware
CONTROLLER_TIMING = ("SPEED_LOOP_TICKS", "CMD_TIMEOUT_TICKS", "ENCODER_TIMEOUT_TICKS")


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
    """The host C compiler (bus/cbuild.py's choice: $CC, else cc, else gcc)."""
    try:
        return cbuild.compiler()
    except cbuild.CBuildError as exc:
        raise FirmwareBuildError(f'{exc}, or run the Python firmware ([wheel] firmware = "python")') from None


def contract_header() -> str:
    """The text of contract.h: ``#define CONTRACT_<NAME> <value>`` for every integer of bus/contract.py
    and ``#define RWC_<NAME>`` for :data:`CONTROLLER_TIMING` of flightsw/wheel/controller.py."""
    lines = ["/* Generated by flightsw/wheel/c/build.py at build time: do not edit. The shared timing",
             " * contract (bus/contract.py, read from bus/adcs.dbc) and the wheel controller's timing",
             " * (flightsw/wheel/controller.py, derived from it), for the C firmware. */",
             "#ifndef ADCS_CONTRACT_H", "#define ADCS_CONTRACT_H", "", "/* bus/contract.py */"]
    for name, value in sorted(vars(contract).items()):
        if name.isupper() and not name.startswith("_") and type(value) is int:
            lines.append(f"#define CONTRACT_{name} {value}")
    lines += ["", "/* flightsw/wheel/controller.py */"]
    for name in CONTROLLER_TIMING:
        value = getattr(controller, name)
        if type(value) is not int or value <= 0:
            raise FirmwareBuildError(f"flightsw/wheel/controller.py: {name} = {value!r}, expected a positive "
                                     "whole number of ticks")
        lines.append(f"#define RWC_{name} {value}")
    return "\n".join(lines + ["", "#endif", ""])


def generate(dst: Path, dbc: Path = DBC) -> None:
    """adcs.h and adcs.c in ``dst``, by cantools' own C generator (its command line), and contract.h."""
    check_axis_layouts(dbc)
    cmd = [sys.executable, "-m", "cantools", "generate_c_source", "--no-floating-point-numbers",
           "--node", "RWC_X", "--database-name", "adcs", "-o", str(dst), str(dbc)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise FirmwareBuildError(f"cantools generate_c_source failed: {done.stderr.strip()}")
    (dst / CONTRACT_H).write_text(contract_header())


def _key(cc: str, flags: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    h.update(DBC.read_bytes())
    h.update(contract_header().encode())
    h.update(" ".join((cc, *flags, cantools.__version__)).encode())
    return h.hexdigest()[:16]


def _build_root() -> Path:
    return build_root(HERE, "wheelfw")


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
        for name in ("adcs.h", "adcs.c", CONTRACT_H):   # the generated sources, for readers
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


def _board_defines(axis: str) -> tuple[str, ...]:
    from bus.slcan_board import BOARD_DONE_ID, BOARD_STATUS_ID
    return (f"-DBOARD_AXIS={AXES.index(axis)}", f"-DBOARD_DONE_ID=0x{BOARD_DONE_ID:03X}",
            f"-DBOARD_STATUS_ID=0x{BOARD_STATUS_ID:03X}")


def board_image(axis: str, cc: str = ARM_CC) -> Path:
    """The board's ELF image for wheel ``axis`` ("X", "Y", "Z"), built first if this source state has
    none yet; its link map is beside it (``.map``)."""
    if axis not in AXES:
        raise ValueError(f"board axis {axis!r}, expected X, Y or Z")
    if not shutil.which(cc):
        raise FirmwareBuildError(f"{cc} not found: install the cross compiler (apt-get install gcc-arm-none-eabi), "
                                 "or run the Python or C firmware")
    flags = (*ARM_FLAGS, "-ffreestanding", "-g", *_board_defines(axis))
    h = hashlib.sha256(_key(cc, flags).encode() + Path(__file__).read_bytes())
    for name in BOARD_FILES:
        h.update((BOARD / name).read_bytes())
    root = _build_root()
    target = root / h.hexdigest()[:16] / f"rwc_board_{axis}.elf"
    if target.is_file():
        return target
    check_newlib(cc, flags)
    tmp = Path(tempfile.mkdtemp(prefix="board-", dir=root))
    try:
        for name in BOARD_FILES:
            shutil.copy2(BOARD / name, tmp / name)
        generate(tmp)
        for name in SOURCES:
            shutil.copy2(HERE / name, tmp / name)
        objects = []
        for name in (*FIRMWARE_C, *BOARD_C):          # one object per source: the map names each
            objects.append(str(tmp / name.replace(".c", ".o")))
            _run([cc, *WARNINGS, *flags, "-I", str(tmp), "-c", str(tmp / name), "-o", objects[-1]])
        elf = tmp / target.name
        _run([cc, *flags, *BOARD_LINK, str(tmp / "mps2_an385.ld"), f"-Wl,-Map={elf.with_suffix('.map')}",
              *objects, "-lc", "-lgcc", "-o", str(elf)])
        target.parent.mkdir(exist_ok=True)
        os.replace(elf.with_suffix(".map"), target.with_suffix(".map"))
        os.replace(elf, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target


def check_newlib(cc: str, flags: tuple[str, ...]) -> None:
    """FirmwareBuildError unless ``cc`` finds newlib's C library for ``flags``: the board takes its
    ``memset`` from there (the compiler names a library it has by its full path, else by its bare name)."""
    found = subprocess.run([cc, *flags, "-print-file-name=libc.a"], capture_output=True, text=True).stdout.strip()
    if not (os.path.isabs(found) and os.path.isfile(found)):
        raise FirmwareBuildError(f"{cc}: newlib's libc.a for {' '.join(ARM_FLAGS[:2])} not found (the board takes "
                                 "memset from it): install libnewlib-arm-none-eabi")


def map_sizes(map_path: Path) -> dict[str, dict[str, int]]:
    """Bytes each input file puts in flash code (``text``: .text, .rodata, the vectors), initialised
    data (``data``, in RAM and its copy in flash) and zeroed data (``bss``), from a GNU ld map."""
    out: dict[str, dict[str, int]] = {}
    kind = None
    pending = None
    for line in map_path.read_text().splitlines():
        if line.startswith("."):
            top = line.split()[0]
            kind = {".text": "text", ".data": "data", ".bss": "bss"}.get(top)
            continue
        if kind is None or not line.startswith(" ") or line.startswith("  "):
            if pending and line.startswith("  ") and line.split()[:1] and line.split()[0].startswith("0x"):
                parts = line.split()
                if len(parts) >= 3:
                    _add(out, parts[2], kind, int(parts[1], 16))
            pending = None
            continue
        parts = line.split()
        if parts and parts[0].startswith(".") and not parts[0].startswith(".ARM"):
            if len(parts) >= 4 and parts[1].startswith("0x"):
                _add(out, parts[3], kind, int(parts[2], 16))
                pending = None
            else:
                pending = parts[0]
    return out


def _add(out: dict[str, dict[str, int]], source: str, kind: str | None, size: int) -> None:
    if kind is None or size == 0:
        return
    name = Path(source.split("(")[0]).name + (f"({source.split('(')[1]}" if "(" in source else "")
    name = name.replace(".o", "").replace("libgcc.a(", "libgcc(")
    entry = out.setdefault(name, {"text": 0, "data": 0, "bss": 0})
    entry[kind] += size


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m flightsw.wheel.c.build", description=__doc__.splitlines()[0])
    p.add_argument("--arm", action="store_true", help="also build Cortex-M0 objects and print their sizes")
    p.add_argument("--board", action="store_true", help="also build the board images (QEMU mps2-an385) and "
                   "print their sizes from the map file")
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
    if args.board:
        try:
            for axis in AXES:
                elf = board_image(axis)
            print(f"wheel firmware board images: {elf.parent}")
            if not shutil.which("qemu-system-arm"):
                print("note: qemu-system-arm not found: [wheel] firmware = \"qemu\" needs it "
                      "(apt-get install qemu-system-arm)", file=sys.stderr)
            for name, s in sorted(map_sizes(elf.with_suffix(".map")).items()):
                print(f"  {name}: text {s['text']} data {s['data']} bss {s['bss']} bytes")
        except FirmwareBuildError as exc:
            print(f"wheel firmware board not built: {exc}", file=sys.stderr)
            return 1 if args.strict else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
