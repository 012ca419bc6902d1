"""The C wheel firmware's builds: warnings as errors (every build), a sanitizer build driven by a
long random script and compared with the Python firmware, no floating point even in the machine
code, a Cortex-M0 object build where arm-none-eabi-gcc is installed, a DBC the firmware cannot serve."""
from __future__ import annotations

import platform
import random
import shutil
import subprocess
from pathlib import Path

import pytest

from bus import contract
from bus.frame import Frame
from bus.receiver import Receiver
from flightsw.wheel.c import RX_REASONS, RX_SYNC, build
from flightsw.wheel import controller
from flightsw.wheel.controller import WheelController

DRIVER = Path(__file__).with_name("c") / "rwc_script.c"


@pytest.fixture(scope="module")
def cc():
    try:
        return build.compiler()
    except build.FirmwareBuildError as exc:
        pytest.skip(str(exc))


def _script(catalogue, axis: str, seed: int, n: int = 20000) -> list[str]:
    """Events of a run, extremes included: huge setpoints, garbage encoder samples and raw frames,
    ticks across the 32-bit wrap, long silences."""
    rnd = random.Random(seed)
    lines, tick, angle, counter, speed = [], rnd.choice([0, 2**32 - 5000]), 0, 0, rnd.randint(-2047, 2047)
    raw_specs = [catalogue[f"RW_ENC_{axis}"], catalogue[f"RW_CMD_{axis}"], catalogue["SYNC"]]
    for _ in range(n):
        r = rnd.random()
        if r < 0.55:
            angle, counter = (angle + speed) % 4096, (counter + (1 if rnd.random() < 0.97 else 2)) % 256
            lines.append(f"E {angle} {int(rnd.random() < 0.98)} {counter}")
        elif r < 0.57:
            lines.append(f"E {rnd.randrange(4096)} {rnd.randrange(2)} {rnd.randrange(256)}")
        elif r < 0.58:
            mode = rnd.randrange(4)
            sp = rnd.choice([rnd.randint(-32768, 32767), rnd.randint(-1023, 1023), rnd.randint(-5000, 5000),
                             rnd.randint(-12000, 12000)])
            lines.append(f"C {mode} {rnd.randrange(16)} {sp}")
        elif r < 0.60:
            spec = rnd.choice(raw_specs)
            data = bytes(rnd.randrange(256) for _ in range(spec.length))
            if rnd.random() < 0.5:                    # a valid CRC on random content
                data = spec.pack(*spec.unpack(data))
            data = data[:rnd.randint(0, len(data))] if rnd.random() < 0.1 else data
            lines.append(f"R {spec.frame_id:x} {data.hex()}")
        elif r < 0.6005:
            tick += rnd.randint(200, 5000)                # silence: timeouts
        else:
            lines.append(f"S {tick % 2**32}")
            tick += 1
            if rnd.random() < 0.001:
                speed = rnd.randint(-2047, 2047)
    return lines


def _python_run(catalogue, axis: str, lines: list[str]) -> list[str]:
    py, rx, out = WheelController(catalogue, axis), Receiver(catalogue), []
    handlers = py.subscriptions()
    for line in lines:
        kind, *args = line.split()
        if kind == "E":
            py._on_encoder(tuple(int(a) for a in args))
        elif kind == "C":
            py._on_command(tuple(int(a) for a in args))
        elif kind == "S":
            sent = []
            py.on_sync(int(args[0]), sent.append)
            out += [f"{m.arbitration_id:03x} {bytes(m.data).hex()}" for m in sent]
        else:
            frame_id, data = int(args[0], 16), bytes.fromhex(args[1] if len(args) > 1 else "")
            before = dict(rx.rejects)
            spec = catalogue.by_id[frame_id]
            fields = rx.accept(Frame(frame_id, data), spec)
            reason = next((k for k, n in rx.rejects.items() if n != before.get(k, 0)), None)
            if frame_id == 0x080:
                out.append(f"r {RX_SYNC if fields is not None else 1 + RX_REASONS.index(reason)}")
            else:
                out.append(f"r {0 if fields is not None else 1 + RX_REASONS.index(reason)}")
                if fields is not None:
                    handlers[spec.name](fields)
    y, u, ref, duty, mode, status = py.filter.y, py.loop.u, py.ref, py.duty, py.mode, py.status
    return out + [f"state {y} {u} {ref} {duty} {mode} {status}"]


def test_sanitizer_build_runs_a_long_random_script_as_the_python_firmware(catalogue, cc, tmp_path):
    """-fsanitize=address,undefined with every finding fatal: no overflow, no out-of-bounds access,
    no undefined shift on 60,000 events, and the output equals the Python firmware's."""
    exe = build.compile_sources(tmp_path, cc, build.SANITIZE_FLAGS, tmp_path / "rwc_script",
                                ("rwc.c", "adcs.c"), extra=(str(DRIVER),))
    for seed, axis in ((1, "X"), (2, "Y"), (3, "Z")):
        lines = _script(catalogue, axis, seed)
        done = subprocess.run([str(exe), str("XYZ".index(axis))], input="\n".join(lines) + "\n",
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
        assert "runtime error" not in done.stderr and "Sanitizer" not in done.stderr
        assert done.stdout.splitlines() == _python_run(catalogue, axis, lines)


def test_sanitizer_catches_what_it_is_there_for(cc, tmp_path):
    """The sanitizer build does fail on a signed overflow (so the test above could fail)."""
    bad = tmp_path / "bad.c"
    bad.write_text("#include <stdint.h>\n#include <stdlib.h>\n"
                   "int main(int argc, char **argv) { int32_t x = INT32_MAX - 1 + argc; (void)argv;\n"
                   "  return (int)(x + atoi(\"5\")) == 0; }\n")
    subprocess.run([cc, *build.SANITIZE_FLAGS, str(bad), "-o", str(tmp_path / "bad")], check=True)
    assert subprocess.run([str(tmp_path / "bad")], capture_output=True).returncode != 0


def test_warnings_are_errors(cc, tmp_path, monkeypatch):
    """Every build uses -Werror with the strict warning set: a conversion warning fails it."""
    assert {"-std=c99", "-Wall", "-Wextra", "-Wconversion", "-Wshadow", "-pedantic", "-Werror"} <= set(build.WARNINGS)
    src = tmp_path / "src"
    src.mkdir()
    for name in build.SOURCES:
        shutil.copy2(build.HERE / name, src / name)
    text = (src / "rwc.c").read_text().replace("st->duty = 0;\n    }\n    st->status",
                                               "st->duty = (int32_t)0 + st->ramp_rem;\n    }\n    st->status")
    assert text != (src / "rwc.c").read_text()
    (src / "rwc.c").write_text(text)
    monkeypatch.setattr(build, "HERE", src)
    with pytest.raises(build.FirmwareBuildError, match="Wconversion"):
        build.compile_sources(tmp_path / "out", cc, ("-c",), tmp_path / "rwc.o", ("rwc.c",))


@pytest.mark.skipif(platform.machine() != "x86_64", reason="-mgeneral-regs-only is checked on x86-64 gcc")
def test_firmware_compiles_without_floating_point_registers(cc, tmp_path):
    """No float in the machine code: gcc refuses any floating-point operation under -mgeneral-regs-only."""
    build.compile_sources(tmp_path, cc, ("-c", "-O2", "-mgeneral-regs-only"), tmp_path / "rwc.o", ("rwc.c",))
    bad = tmp_path / "f.c"
    bad.write_text("double half(int x) { return x * 0.5; }\n")
    assert subprocess.run([cc, "-c", "-mgeneral-regs-only", str(bad), "-o", str(tmp_path / "f.o")],
                          capture_output=True).returncode != 0


@pytest.mark.skipif(shutil.which(build.ARM_CC) is None, reason="arm-none-eabi-gcc not installed")
def test_cortex_m0_objects_build_and_link_without_float_helpers(tmp_path):
    sizes = build.arm_objects(tmp_path)
    assert sizes["rwc.c"]["text"] > 0 and sizes["rwc.c"]["data"] == 0 and sizes["rwc.c"]["bss"] == 0
    nm = build.ARM_CC.replace("gcc", "nm")
    undefined = subprocess.run([nm, "-u", str(tmp_path / "rwc.o")], capture_output=True, text=True, check=True).stdout
    assert "__aeabi_" in undefined                       # 64-bit integer helpers, so the check can see them
    assert not [s for s in undefined.split() if s.startswith(("__aeabi_d", "__aeabi_f", "__aeabi_i2d"))]
    elf = tmp_path / "fw.elf"                            # linked as an MCU would: unused codecs dropped
    subprocess.run([build.ARM_CC, *build.ARM_FLAGS, "-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections",
                    "-Wl,-e,rwc_step", "-Wl,-u,rwc_init", "-Wl,-u,rwc_receive", "-Wl,-u,rwc_on_encoder",
                    "-Wl,-u,rwc_on_command", str(tmp_path / "rwc.o"), str(tmp_path / "adcs.o"), "-o", str(elf)],
                   check=True)
    symbols = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    assert "rwc_step" in symbols and "__aeabi_dcmp" not in symbols


def test_a_dbc_whose_axes_differ_is_refused(tmp_path):
    text = build.DBC.read_text().replace(" SG_ SETPOINT : 8|16@1- (1,0) [-12000|12000] \"\" RWC_Y",
                                         " SG_ SETPOINT : 8|16@1- (1,0) [-6000|6000] \"\" RWC_Y")
    assert text != build.DBC.read_text()
    dbc = tmp_path / "adcs.dbc"
    dbc.write_text(text)
    with pytest.raises(build.FirmwareBuildError, match="RW_CMD_Y must have the layout of RW_CMD_X"):
        build.check_axis_layouts(dbc)
    build.check_axis_layouts()



def test_contract_header_carries_the_contract_and_the_controller_timing():
    header = build.contract_header()
    for name in ("TICK_MS", "TICKS_PER_S", "WHEEL_LOOP_TICKS", "HEARTBEAT_TICKS", "HB_OPERATIONAL", "PWM_FULL_SCALE"):
        assert f"#define CONTRACT_{name} {getattr(contract, name)}\n" in header
    for name in build.CONTROLLER_TIMING:
        assert f"#define RWC_{name} {getattr(controller, name)}\n" in header
    assert "TICK_S " not in header                    # floats stay out of the integer firmware


def test_rwc_c_writes_no_number_the_contract_header_owns():
    """No #define in rwc.c / rwc.h with a bare number where contract.h has the name."""
    owned = {line.split()[1].split("_", 1)[1] for line in build.contract_header().splitlines()
             if line.startswith("#define ") and len(line.split()) == 3} | {"DUTY_MAX"}   # rwc.c's PWM full scale
    for name in ("rwc.c", "rwc.h"):
        for line in (build.HERE / name).read_text().splitlines():
            parts = line.split()
            if len(parts) >= 3 and parts[0] == "#define" and parts[1] in owned:
                assert not parts[2].rstrip("uU").isdigit(), f"{name}: {line.strip()}"


def test_the_firmware_follows_a_changed_contract(cc, tmp_path, monkeypatch, catalogue):
    """A heartbeat period of 40 ticks in bus/contract.py gives a C firmware beating every 40 ticks:
    the number reaches rwc.c only through the generated header."""
    hb = f"{catalogue['HB_RWC_X'].frame_id:03x} "

    def beats(out: Path) -> int:
        out.mkdir()
        exe = build.compile_sources(out, cc, ("-O0",), out / "rwc_script", ("rwc.c", "adcs.c"), extra=(str(DRIVER),))
        done = subprocess.run([str(exe), "0"], input="".join(f"S {t}\n" for t in range(400)),
                              capture_output=True, text=True, timeout=60, check=True)
        return sum(line.startswith(hb) for line in done.stdout.splitlines())

    assert beats(tmp_path / "as_is") == 400 // contract.HEARTBEAT_TICKS
    monkeypatch.setattr(contract, "HEARTBEAT_TICKS", 40)
    assert beats(tmp_path / "changed") == 10


@pytest.mark.skipif(shutil.which(build.ARM_CC) is None, reason="arm-none-eabi-gcc not installed")
def test_board_images_carry_the_same_rwc_c_with_only_memset_of_the_c_library_and_the_map_accounts_for_them():
    elf = build.board_image("Y")
    assert build.board_image("Y") == elf                 # built once per source state
    sizes = build.map_sizes(elf.with_suffix(".map"))
    assert {"rwc", "adcs", "startup", "uart_cmsdk", "slcan", "main"} <= set(sizes)
    assert [name for name in sizes if "libc" in name] == ["libc.a(lib_a-memset)"]   # newlib's memset, nothing else
    assert sizes["rwc"]["data"] == sizes["rwc"]["bss"] == 0       # rwc.c keeps its state in the caller's struct
    out = subprocess.run([build.ARM_CC.replace("gcc", "size"), "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sections = {line.split()[0]: int(line.split()[1]) for line in out.splitlines()[2:] if line.strip()}
    for kind in ("text", "bss"):                         # the map's files add up to the sections, but for fill
        assert 0 <= sections[f".{kind}"] - sum(s[kind] for s in sizes.values()) < 16
    nm = subprocess.run([build.ARM_CC.replace("gcc", "nm"), str(elf)], capture_output=True, text=True, check=True).stdout
    assert "rwc_step" in nm and "malloc" not in nm and "__aeabi_d" not in nm
    with pytest.raises(ValueError, match="expected X, Y or Z"):
        build.board_image("W")


def test_a_cross_compiler_without_newlib_is_named_with_the_package_to_install(tmp_path):
    fake = tmp_path / "arm-none-eabi-gcc"
    fake.write_text("#!/bin/sh\necho libc.a\n")                # what gcc prints for a library it lacks
    fake.chmod(0o755)
    with pytest.raises(build.FirmwareBuildError, match="install libnewlib-arm-none-eabi"):
        build.check_newlib(str(fake), build.ARM_FLAGS)
    if shutil.which(build.ARM_CC):
        build.check_newlib(build.ARM_CC, build.ARM_FLAGS)        # the real one here has it
