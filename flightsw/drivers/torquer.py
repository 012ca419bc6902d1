"""OBC driver of the magnetorquers: MTQ_CMD out once per magnetic period, MTQ_TLM in for FDIR.

Command (bus/adcs.dbc, BO_ 565): ON_X, ON_Y, ON_Z = signed on-time counts of 10 ms (the DBC scale,
checked at construction), |n| <= 80 (80 % of the 1 s period; the coil-free 20 % is the
magnetometer's window).  The counts come from the caller (the on-time scheduler,
flightsw/mtq/on_time.py) through ``command((nx, ny, nz))``.  The frame goes out on the tick just
before a period start, tick % period_ticks == period_ticks - 1, so it reaches the torquer before
SYNC(period start), where the torquer latches it (plant/devices/torquer.py).  A command is used for
one period only: after sending, the driver falls back to zeros, so a control task that stops
commanding leaves the coils off (as the torquer does when no command arrives); a frame is still sent
every period (zeros), which also tells the torquer the OBC is alive.  Call ``command`` before the
driver's ``on_sync`` of tick period_ticks - 1, or it applies one period later.

With SecOC on (``secoc_config``, bus/secoc.py) the command goes out as the authenticated MTQ_CMD_AUTH.

Telemetry (BO_ 693): at each period start the torquer reports the on-times applied in the period
that just ended and a STATUS bit per open coil (1 X, 2 Y, 4 Z).  The driver pairs it with the command
it sent for that period: ``mismatch`` is True when an axis without an open-coil bit applied something
other than what was commanded (counted in ``mismatches``).  Timing as the sensor drivers:
sample_tick = arrival_tick - 1 = the period start tick the telemetry was sent at.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from bus import secoc
from bus.catalogue import Catalogue
from bus.contract import MAGNETIC_PERIOD_TICKS, MAX_ON_COUNTS, ON_TIME_LSB_MS, cycle_ticks
from bus.nodes import AXES

CMD_FRAME, TLM_FRAME = "MTQ_CMD", "MTQ_TLM"
MAX_COUNTS = MAX_ON_COUNTS           # at most 80 % of a 1 s period (MTQ_CMD range, bus/contract.py)
PERIOD_TICKS = MAGNETIC_PERIOD_TICKS  # 1 s magnetic control period (MTQ_CMD cycle)
DEFAULT_STALE_TICKS = 2 * cycle_ticks(TLM_FRAME)   # two missed telemetry frames (400)
OPEN_COIL_BITS = (1, 2, 4)          # MTQ_TLM STATUS, per axis (bus/adcs.dbc CM_ of BO_ 693)


@dataclass(frozen=True)
class TorquerTelemetry:
    applied_counts: tuple[int, int, int]     # on-time counts applied in the reported period
    open_coils: tuple[bool, bool, bool]
    period_start_tick: int                   # first tick of the reported period
    commanded_counts: tuple[int, int, int] | None    # what this driver sent for it (None: unknown)
    mismatch: bool
    arrival_tick: int


class TorquerDriver:
    """The OBC's view of the torquer coils."""

    name = "OBC torquer driver"

    def __init__(self, catalogue: Catalogue, stale_ticks: int = DEFAULT_STALE_TICKS,
                 period_ticks: int = PERIOD_TICKS, max_counts: int = MAX_COUNTS,
                 secoc_config: secoc.SecOcConfig | None = None) -> None:
        for pname, v in (("stale_ticks", stale_ticks), ("period_ticks", period_ticks), ("max_counts", max_counts)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{pname}: {v!r} must be an integer >= 1")
        cmd, tlm = catalogue[CMD_FRAME], catalogue[TLM_FRAME]
        for spec in (cmd, tlm):
            sig = {s.name: s for s in spec.signals}
            for a in AXES:
                s = sig[f"ON_{a}"]
                if not math.isclose(s.scale, ON_TIME_LSB_MS) or s.unit != "ms":
                    raise ValueError(f"{spec.name}.ON_{a}: scale {s.scale} {s.unit} in the DBC; this driver "
                                     f"sends counts of {ON_TIME_LSB_MS} ms")
                if max_counts > min(s.raw_max, -s.raw_min):
                    raise ValueError(f"max_counts: {max_counts} exceeds the DBC range of {spec.name}.ON_{a} "
                                     f"([{s.raw_min}, {s.raw_max}])")
        cmd.expect_payload(*(f"ON_{a}" for a in AXES))
        self._tlm_fields = tlm.getter(*(f"ON_{a}" for a in AXES), "STATUS")
        self.stale_ticks = stale_ticks
        self.period_ticks = period_ticks
        self.max_counts = max_counts
        self._tx = secoc.sender(catalogue, CMD_FRAME, secoc_config)
        self.pending: tuple[int, int, int] = (0, 0, 0)       # for the next period
        self._sent: dict[int, tuple[int, int, int]] = {}     # period start tick -> counts sent for it
        self.tick = -1
        self.telemetry: TorquerTelemetry | None = None
        self.last_tick = -1                                  # arrival tick of the latest MTQ_TLM
        self.commands_sent = self.tlm_frames = self.mismatches = 0

    def command(self, counts: tuple[int, int, int]) -> None:
        """Signed on-time counts (10 ms each) per axis for the next period; |n| <= max_counts."""
        if not isinstance(counts, (tuple, list)) or len(counts) != 3:
            raise ValueError(f"counts: {counts!r} must be three integers (X, Y, Z)")
        for a, n in zip(AXES, counts):
            if isinstance(n, bool) or not isinstance(n, int) or abs(n) > self.max_counts:
                raise ValueError(f"counts[{a}]: {n!r} must be an integer with |n| <= {self.max_counts}")
        self.pending = (int(counts[0]), int(counts[1]), int(counts[2]))

    def subscriptions(self):
        return {TLM_FRAME: self._on_tlm}

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        if tick % self.period_ticks == self.period_ticks - 1:
            counts, self.pending = self.pending, (0, 0, 0)
            secoc.send_frame(send, self._tx, *counts)
            start = tick + 1
            self._sent[start] = counts
            self._sent.pop(start - 3 * self.period_ticks, None)
            self.commands_sent += 1

    def _on_tlm(self, fields: tuple) -> None:
        arrival = self.tick + 1
        self.tlm_frames += 1
        nx, ny, nz, status = self._tlm_fields(fields)
        applied = (int(nx), int(ny), int(nz))
        open_coils = tuple(bool(status & bit) for bit in OPEN_COIL_BITS)
        start = arrival - 1 - self.period_ticks
        commanded = self._sent.get(start)
        mismatch = commanded is not None and any(
            not o and n != c for n, c, o in zip(applied, commanded, open_coils))
        if mismatch:
            self.mismatches += 1
        self.telemetry = TorquerTelemetry(applied, open_coils, start, commanded, mismatch, arrival)
        self.last_tick = arrival

    def stale(self, tick: int | None = None) -> bool:
        """No MTQ_TLM for more than ``stale_ticks`` (or none ever)."""
        now = self.tick if tick is None else tick
        return self.last_tick < 0 or now - self.last_tick > self.stale_ticks

    @property
    def open_coils(self) -> tuple[bool, bool, bool]:
        return (False, False, False) if self.telemetry is None else self.telemetry.open_coils
