"""The wheel controller board under QEMU: one emulated Cortex-M per wheel, its UART as a TCP port.

:class:`QemuBoard` starts ``qemu-system-arm -machine mps2-an385`` on the board image of one axis
(flightsw/wheel/c/build.py ``board_image``), the board's UART0 a TCP server on 127.0.0.1 that
QEMU opens before the guest runs (``server=on,wait=on``), and connects python-can's ``slcan``
interface to it through pyserial's ``socket://`` URL: the bus a USB-CAN adapter would give.
``-icount shift=0``: the emulated core's virtual clock advances 1 ns per instruction executed, so
its SysTick (25 MHz, the AN385 system clock) counts one per 40 instructions, whatever the host's
load, and the guest sleeps (WFI) between frames instead of spinning a host core.

No process is left behind: QEMU runs in its own process group, the kernel kills it when this
process dies (``prctl(PR_SET_PDEATHSIG)``, tools/parent_death.py), and :meth:`close` (also
run at exit) kills the group.
"""
from __future__ import annotations

import atexit
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

from bus.slcan_board import open_link
from tools.loopback import free_port
from tools.parent_death import die_with_parent

QEMU = "qemu-system-arm"
MACHINE = "mps2-an385"
ICOUNT_SHIFT = 0                    # 2**0 ns of virtual time per instruction
SYSTICK_HZ = 25_000_000             # AN385 SYSCLK: SysTick's processor clock source (board.h)
INSTRUCTIONS_PER_COUNT = 1e9 / SYSTICK_HZ / 2 ** ICOUNT_SHIFT     # 40 at shift 0
START_TIMEOUT_S = 20.0              # QEMU listening and the board answering V
PORT_ATTEMPTS = 3                   # a port taken between our probe and QEMU's bind: try another
QEMU_MISSING = (f"{QEMU} not found: install it (apt-get install qemu-system-arm), or run the Python or C "
                "firmware ([wheel] firmware = \"python\" | \"c\")")


class BoardStartError(ValueError):
    """The board could not be started here (no QEMU, no cross compiler, QEMU failed): one line."""


def qemu_command(elf: Path, port: int) -> list[str]:
    return [QEMU, "-machine", MACHINE, "-nodefaults", "-nic", "none", "-display", "none", "-monitor", "none",
            "-icount", f"shift={ICOUNT_SHIFT}", "-serial", f"tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on",
            "-kernel", str(elf)]


class QemuBoard:
    """One emulated board running ``elf``; ``bus`` is its python-can slcan bus once started."""

    def __init__(self, elf: Path, name: str, start_timeout_s: float = START_TIMEOUT_S) -> None:
        if shutil.which(QEMU) is None:
            raise BoardStartError(QEMU_MISSING)
        self.name = name
        self.proc: subprocess.Popen | None = None
        self._log = tempfile.TemporaryFile()
        atexit.register(self.close)
        for _ in range(PORT_ATTEMPTS):
            self.port = free_port()
            self.proc = subprocess.Popen(qemu_command(elf, self.port), stdin=subprocess.DEVNULL,
                                         stdout=self._log, stderr=self._log, start_new_session=True,
                                         preexec_fn=die_with_parent if sys.platform.startswith("linux") else None)
            self.bus = self._connect(time.monotonic() + start_timeout_s)
            if self.bus is not None:
                return
        self.close()
        raise BoardStartError(f"{name}: {QEMU} did not start the board: {self.describe()}")

    @property
    def channel(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def _connect(self, deadline: float) -> can.BusABC | None:
        """python-can's slcan bus on the board's UART once QEMU listens (None: QEMU exited)."""
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return None
            try:
                return open_link(self.channel, max(0.1, deadline - time.monotonic()))
            except can.CanInitializationError:          # QEMU not listening yet
                time.sleep(0.05)
            except TimeoutError:
                break
        self.close()
        raise BoardStartError(f"{self.name}: the board did not answer on {self.channel} within the start "
                              f"timeout: {self.describe()}")

    def describe(self) -> str:
        """QEMU's state and its last line of output, for an error message."""
        if self.proc is None:
            return "QEMU not started"
        code = self.proc.poll()
        self._log.seek(0)
        last = (self._log.read().decode(errors="replace").strip().splitlines() or [""])[-1][:200]
        state = f"QEMU (pid {self.proc.pid}) " + ("still running" if code is None else f"exited with code {code}")
        return state + (f": {last}" if last else "")

    def close(self) -> None:
        """Close the link and kill QEMU's process group (idempotent)."""
        bus, self.bus = getattr(self, "bus", None), None
        if bus is not None:
            try:
                bus.shutdown()
            except (can.CanError, OSError):
                pass
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=10)
