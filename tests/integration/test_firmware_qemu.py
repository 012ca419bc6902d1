"""Processor in the loop: the wheel firmware's board build, on an emulated Cortex-M per wheel (QEMU
mps2-an385), on the bus through python-can's slcan interface, is bit-exact with the Python
firmware; faults on the serial line are caught by the firmware's own checks; a board that dies
ends the run with one line naming it, and no QEMU outlives the run (docs/processor-in-the-loop.md).

Skipped where QEMU or the cross compiler is not installed (.ci/run installs both)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from bus import slcan_board
from bus.integrity import RESYNC_FRAMES
from bus.catalogue import default_catalogue
from flightsw.wheel.c import build
from tools import scenario
from tools.commands.cli import main
from tools.composition.qemu_board import QEMU
from tools.composition.wheel_firmware import board_report
from tools.composition.wheel_system import WheelSystem

pytestmark = pytest.mark.skipif(
    shutil.which(QEMU) is None or shutil.which(build.ARM_CC) is None,
    reason=f"processor in the loop needs {QEMU} and {build.ARM_CC} (apt-get install qemu-system-arm "
           "gcc-arm-none-eabi; .ci/run installs them)")

ROOT = Path(__file__).resolve().parents[2]
WHEEL_STEP_SPEEDUP = 20     # wheel-step's timeline 20 times faster: its duty and speed steps in 8.5 s
MISSION_S = "10"            # the mission's start (the full 120 s: docs/processor-in-the-loop.md)


def _qemu_children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and b"qemu-system-arm" in (stat.parent / "cmdline").read_bytes():
                found.append(int(stat.parent.name))
        except (OSError, IndexError, ValueError):
            continue
    return found


def _modes(log: bytes, name: str) -> set[int]:
    spec = default_catalogue()[name]
    tag = f"{spec.frame_id:03X}#".encode()
    return {spec.unpack(bytes.fromhex(line.split(tag)[1].split()[0].decode()))[0]
            for line in log.splitlines() if tag in line}


def _check_boards(boards: dict, ticks: int) -> None:
    assert set(boards) == {"RWC_X", "RWC_Y", "RWC_Z"}
    for board in boards.values():                     # every SYNC answered and stepped on the board
        assert board["steps"] == ticks and board["done_timeouts"] == 0 and board["rx_rejects"] == {}
        assert 0 < board["step_instructions_mean"] <= board["step_instructions_max"] <= board["tick_instructions_max"]
        assert board["tick_budget_used_pct_max"] < 100


def test_wheel_step_bus_log_is_byte_identical_with_the_firmware_on_emulated_boards(tmp_path):
    logs = {}
    for firmware in ("python", "qemu"):
        scn = scenario.load("wheel-step", {"scenario": {"duration_s": 170.0 / WHEEL_STEP_SPEEDUP},
                                           "wheel": {"firmware": firmware}})
        for event in scn.timeline:
            event["t_s"] /= WHEEL_STEP_SPEEDUP
        system = WheelSystem(scn, log_path=tmp_path / f"{firmware}.log")
        system.run()
        logs[firmware] = (tmp_path / f"{firmware}.log").read_bytes()
        if firmware == "qemu":
            _check_boards(board_report(system.controllers.values())["boards"], scn.n_ticks)
    assert len(logs["qemu"]) > 300_000 and logs["qemu"] == logs["python"]
    assert _modes(logs["qemu"], "RW_CMD_X") >= {1, 2}        # duty, then speed commands on the test stand


def test_mission_start_bus_log_is_byte_identical_with_the_firmware_on_emulated_boards(tmp_path):
    summaries, logs = {}, {}
    for firmware in ("python", "qemu"):
        out = tmp_path / firmware
        assert main(["sim", "--duration", MISSION_S, "--firmware", firmware, "--bus-log", "text", "--out", str(out)]) == 0
        logs[firmware] = (out / "bus.log").read_bytes()
        summaries[firmware] = json.loads((out / "summary.json").read_text())
    assert summaries["qemu"]["firmware"] == "qemu" and len(logs["qemu"]) > 300_000 and logs["qemu"] == logs["python"]
    for key in ("frames", "bus_load_pct", "frames_rejected", "mode_timeline"):
        assert summaries["qemu"][key] == summaries["python"][key]
    _check_boards(summaries["qemu"]["boards"], round(float(MISSION_S) / 0.005))


def test_faults_on_the_serial_line_are_counted_by_the_firmwares_own_checks():
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": 2.0}, "wheel": {"firmware": "qemu", "firmware_axes": "X"}})
    system = WheelSystem(scn)
    board = system.controllers["X"]

    def line(tick: int, msg: can.Message):
        if msg.arbitration_id == 0x121 and tick == 100:
            return None                                  # an encoder frame lost
        if msg.arbitration_id == 0x121 and tick == 150:
            data = bytearray(msg.data)
            data[0] ^= 0x04                              # one bit flipped, still a well-formed line
            return can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=False)
        if msg.arbitration_id == 0x121 and tick == 200:
            return b"t1214QZ10010\r"                    # garbled past the SLCAN syntax
        if msg.arbitration_id == 0x080 and tick == 249:
            return None                                  # SYNC(250) lost
        return msg

    board.line_fault = line
    system.run()
    # lost 100: 101 skipped; bad CRC at 150: 151 skipped; garbled at 200: 201 skipped; 102, 152, 202 resume;
    # SYNC(250) lost: 251.. are a jump, followed after RESYNC_FRAMES in a row (bus/integrity.py)
    assert board.rx_rejects == {"bad_crc": 1, "counter_skipped": 3, "tick_out_of_window": RESYNC_FRAMES - 1}
    assert board.line_errors == 1 and board.done_timeouts == 0
    assert len(board.step_counts) == scn.n_ticks - RESYNC_FRAMES   # SYNC 250 lost, 251.. refused (out of window)
    assert board.board.proc.poll() is not None           # QEMU gone with the run


def test_a_board_that_dies_ends_the_run_with_one_line_naming_it(tmp_path, monkeypatch, capsys):
    on_sync = slcan_board.SlcanBoardNode.on_sync

    def dying(self, tick, send):
        if self.name == "RWC_Y" and tick == 50:
            os.kill(self.board.proc.pid, signal.SIGKILL)
            self.board.proc.wait(timeout=10)
        on_sync(self, tick, send)

    monkeypatch.setattr(slcan_board.SlcanBoardNode, "on_sync", dying)
    boards = []
    monkeypatch.setattr(WheelSystem, "run", lambda self, *a, _run=WheelSystem.run, **k: (
        boards.extend(self.controllers.values()), _run(self, *a, **k))[1])
    assert main(["sim", "--scenario", "wheel-step", "--duration", "2", "--firmware", "qemu", "--out", str(tmp_path / "o")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("adcs sim: error:")]
    assert len(err) == 1 and "RWC_Y: the board stopped at tick 51" in err[0] and "exited with code -9" in err[0], err
    assert all(b.board.proc.poll() is not None for b in boards)     # the other two killed as well


def test_no_qemu_outlives_a_killed_run(tmp_path):
    cmd = [sys.executable, "-m", "tools.commands.cli", "sim", "--scenario", "wheel-step", "--duration", "60",
           "--firmware", "qemu", "--bus-log", "none", "--out", str(tmp_path / "o")]
    run = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(children := _qemu_children(run.pid)) < 3 and time.monotonic() < deadline and run.poll() is None:
            time.sleep(0.2)
        assert len(children) == 3
    finally:
        run.kill()                                       # SIGKILL: no atexit, no finally in the run
        run.wait(timeout=10)
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{pid}").exists() for pid in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in children if Path(f"/proc/{pid}").exists()]


def test_a_board_on_a_serial_port_takes_the_same_bridge(tmp_path):
    """firmware = "slcan": the bridge on a port it is given (a real board; here a QEMU started by hand)."""
    from tools.composition.qemu_board import QemuBoard
    external = QemuBoard(build.board_image("Z"), "bench board")
    external.bus.shutdown()                  # hand the port over: QEMU's server takes the next client
    external.bus = None
    try:
        logs = {}
        for firmware in ("python", "slcan"):
            over = {"scenario": {"duration_s": 1.0}, "wheel": {"firmware": firmware, "firmware_axes": "Z",
                                                               "board_channels": external.channel}}
            log = tmp_path / f"{firmware}.log"
            WheelSystem(scenario.load("wheel-step", over), log_path=log).run()
            logs[firmware] = log.read_bytes()
        assert logs["slcan"] == logs["python"]
        assert external.proc.poll() is None     # a board the run did not start is not the run's to stop
    finally:
        external.close()
    with pytest.raises(ValueError, match="one serial port per axis"):
        scenario.load("wheel-step", {"wheel": {"firmware": "slcan", "firmware_axes": "XY", "board_channels": "/dev/ttyUSB0"}})
