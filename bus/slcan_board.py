"""A board behind a serial CAN adapter, as a node: its frames over SLCAN, in lockstep.

:class:`SlcanBoardNode` sits in a node host (bus/host.py) in place of the firmware it carries. The
frames the board listens to (SYNC and its own ones, ``listen``) are taken raw from the host as
they arrive and handed to python-can's ``slcan`` interface (Lawicel ASCII lines over a serial
port, or pyserial's ``socket://`` URL of an emulated board's UART); at SYNC(k) the node waits,
bounded, for the board's completion frame DONE, and sends every frame the board sent before it
onto the bus in the board's order. So the board's frames of tick k leave in the node's place among
the host's nodes, as the in-process firmware's do, and the bus log is the same.

The board's answer per SYNC line (flightsw/wheel/c/board/main.c): its frames, STATUS (the low byte
of each receive-check counter) when one changed, then DONE. DONE and STATUS ids are outside the
DBC and never reach the bus. A board that stops answering ends the run with :class:`BoardLost`,
naming the board; a SYNC lost on the serial line costs one bounded wait (``done_timeouts``).
"""
from __future__ import annotations

import errno
import socket
import time
from typing import Callable

import can

from bus.nodes import SYNC_ID

BOARD_DONE_ID = 0x7F0           # board -> bridge: one per SYNC line (main.c documents the bytes)
BOARD_STATUS_ID = 0x7F1         # board -> bridge: rwc_receive's reject counters, when one changed
DONE_TIMEOUT_S = 10.0           # the longest wait for DONE: a step takes milliseconds, 0.6 s seen on a
                                # host loaded 12 times over its cores; a wait cut short loses frames
RX_REASONS = ("wrong_length", "bad_crc", "counter_repeated", "counter_skipped", "out_of_range",
              "tick_out_of_window")     # rwc.h RWC_RX_1..6, named as bus/receiver.py names them
RX_SYNC = 8                     # rwc.h RWC_RX_SYNC: the SYNC was accepted and the board stepped
BOARD_VERSION = (1, 1)          # the board's answer to V (main.c): "V0101"


def open_link(channel: str, timeout_s: float) -> can.BusABC:
    """python-can's slcan bus on ``channel`` (a serial port, ``/dev/ttyUSB0@921600``, or pyserial's
    ``socket://host:port``), once the board there answers V with :data:`BOARD_VERSION`; bounded by
    ``timeout_s``. Raises ``can.CanInitializationError`` if the port does not open, TimeoutError if
    nothing answers."""
    bus = can.Bus(interface="slcan", channel=channel, sleep_after_open=0)
    sock = getattr(bus.serialPortOrig, "_socket", None)      # pyserial's socket:// port
    if sock is not None:            # a frame per line: no Nagle delay against the peer's delayed ACK
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    if bus.get_version(timeout_s) != BOARD_VERSION:
        bus.shutdown()
        raise TimeoutError(f"no wheel board answered on {channel} within {timeout_s:g} s (expected V0101 to V)")
    return bus


class BoardLost(ConnectionError):
    """The board's serial link closed: one line naming the board (``strerror``) and its port
    (``filename``); the command line prints it and exits with 2, as for any device gone."""


class SlcanBoardNode:
    """The node of a board on ``bus`` (an slcan bus): ``listen`` are the frame names it gets."""

    def __init__(self, name: str, bus: can.BusABC, listen: tuple[str, ...], channel: str = "",
                 describe: Callable[[], str] = lambda: "",
                 line_fault: Callable[[int, can.Message], can.Message | None] | None = None,
                 done_timeout_s: float = DONE_TIMEOUT_S) -> None:
        """``describe()``: why the board may have gone (its process's state), for :class:`BoardLost`;
        ``line_fault(tick, msg)``: what the serial line carries of ``msg``, a fault model: a frame (its
        line), bytes (written as they are, a line garbled past SLCAN's syntax) or None (lost)."""
        self.name = name
        self.bus = bus
        self.channel = channel
        self.listen = listen
        self.describe = describe
        self.line_fault = line_fault
        self.done_timeout_s = done_timeout_s
        self.tick = -1
        self.rejects = dict.fromkeys(RX_REASONS, 0)
        self._seen = bytes(len(RX_REASONS))
        self.done_timeouts = 0          # SYNCs the board never answered (lost on the line)
        self.line_errors = 0            # lines the board could not parse, bytes it lost (its DONE's count)
        self.unparsable = 0             # lines from the board python-can could not parse
        self.late = 0                   # answers to an earlier SYNC, after its wait ended: dropped
        self.wait_s_max = 0.0           # the longest wait for a DONE (wall clock)
        self.step_counts: list[int] = []    # SysTick counts in rwc_step per SYNC accepted
        self.busy_counts: list[int] = []    # SysTick counts from the SYNC line to DONE
        self.pending: list[int] = []    # the ticks of the SYNC lines sent and not answered yet

    def subscriptions(self) -> dict[str, Callable[[tuple], None]]:
        return {}

    def raw_subscriptions(self) -> dict[str, Callable[[can.Message], None]]:
        """Frames the host hands over as received (bus/host.py), SYNC included, before the tick runs."""
        return dict.fromkeys(self.listen, self._forward)

    def _forward(self, msg: can.Message) -> None:
        if self.line_fault is not None:
            msg = self.line_fault(self.tick, msg)
            if msg is None:
                return
        try:
            if isinstance(msg, bytes):
                self.bus.serialPortOrig.write(msg)
                return
            self.bus.send(msg)
        except (can.CanError, OSError):
            raise self._lost("its serial link closed") from None
        if msg.arbitration_id == SYNC_ID and msg.dlc:
            self.pending.append(msg.data[0])

    def on_sync(self, tick: int, send: Callable[[can.Message], None]) -> None:
        """Wait (bounded) for the board's DONE of this SYNC; send the frames it sent before it."""
        self.tick = tick
        out: list[can.Message] = []
        start = time.monotonic()
        deadline = start + self.done_timeout_s
        while self.pending:
            left = deadline - time.monotonic()
            if left <= 0:
                self.done_timeouts += 1
                self.pending.clear()
                out.clear()
                break
            try:
                msg = self.bus.recv(left)
            except ValueError:                  # a line garbled on the way back: python-can's parse
                self.unparsable += 1
                continue
            except (can.CanError, OSError):
                raise self._lost("its serial link closed") from None
            if msg is None:
                continue
            if msg.arbitration_id == BOARD_DONE_ID and len(msg.data) == 8:
                self._done(bytes(msg.data))
                if msg.data[7] in self.pending:         # the answer to a SYNC still awaited
                    del self.pending[:self.pending.index(msg.data[7]) + 1]
                    if not self.pending:
                        break
                self.late += len(out)               # a SYNC's answer after its wait ended: dropped
                out.clear()
            elif msg.arbitration_id == BOARD_STATUS_ID and len(msg.data) == len(RX_REASONS):
                self._status(bytes(msg.data))
            else:
                out.append(msg)
        self.wait_s_max = max(self.wait_s_max, time.monotonic() - start)
        for msg in out:
            send(can.Message(arbitration_id=msg.arbitration_id, data=msg.data, is_extended_id=False))

    def _done(self, d: bytes) -> None:
        if d[0] == RX_SYNC:
            self.step_counts.append(d[2] | d[3] << 8)
        self.busy_counts.append(d[4] | d[5] << 8)
        self.line_errors += (d[6] - self.line_errors) & 0xFF

    def _status(self, d: bytes) -> None:
        for reason, now, before in zip(RX_REASONS, d, self._seen):
            self.rejects[reason] += (now - before) & 0xFF
        self._seen = d

    @property
    def rx_rejects(self) -> dict[str, int]:
        """The board's receive-check rejects by reason (rwc.c's counters, as the board reported them)."""
        return {r: n for r, n in self.rejects.items() if n}

    def _lost(self, why: str) -> BoardLost:
        extra = self.describe()
        return BoardLost(errno.ECONNRESET, f"{self.name}: the board stopped at tick {self.tick + 1}: {why}"
                         + (f"; {extra}" if extra else ""), self.channel or None)
