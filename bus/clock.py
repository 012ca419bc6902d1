"""The time master: SYNC frames carrying the tick counter, in lockstep or paced by the wall clock.

Lockstep (software in the loop, PX4 SITL style): SYNC(k+1) goes out only when every participant
has sent TICK_DONE(k); a run is as fast as the code allows and repeatable bit for bit. A
participant that stays silent raises LockstepTimeout naming it.

Real time (hardware in the loop): SYNC(k) goes out at t0 + k * TICK_S / speed (TICK_S: bus/contract.py);
nobody is waited for. The lateness of every SYNC is recorded; an overrun is a SYNC later than one whole
tick, or a participant whose TICK_DONE(k-1) had not arrived when SYNC(k) went out (a rate-group slip).
Each overrun is an event (``RealtimeReport.events``: tick, lateness, cause; the first
``MAX_OVERRUN_EVENTS`` are kept, all are counted) and a warning on the ``bus.clock`` logger.

TICK_DONE: the master takes a participant's TICK_DONE(t) when its CRC (with SecOC on: its MAC,
bus/secoc.py) is right and t is ahead of what that participant reported and not ahead of the last
SYNC sent; anything else is counted (``tick_out_of_window``, ``counter_repeated``) and changes
nothing, so forged TICK_DONE frames of other ticks can neither stop a run nor move it. (Without
SecOC a forged TICK_DONE of the very tick announced is taken as the genuine one would be: in one
process that changes nothing, the participants have run; across processes it can release the next
SYNC before that participant finished.) With SecOC on the master sends SYNC_MAC before each SYNC.
"""
from __future__ import annotations

import gc
import logging
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable

import can

from bus import secoc
from bus.catalogue import Catalogue
from bus.contract import TICK_S, TICKS_PER_S
from bus.integrity import RESYNC_FRAMES
from bus.lockstep_bus import LockstepBus
from bus.nodes import SYNC_ID
from bus.transmitter import Transmitter

Pump = Callable[[], int]
Wait = Callable[[float], None]
REMOTE_WAIT_SLICE_S = 0.05      # longest single wait for input from another process
MAX_OVERRUN_EVENTS = 100        # overrun events kept in a report (the count has them all)
GC_EVERY_TICKS = TICKS_PER_S    # real time: a young-generation collection once a second...
GC_SLACK_FRACTION = 0.5         # ...run in a tick's slack, when at least this share of the period is left
POLL_SLEEP_S = 0.0005           # real time: longest sleep between polls of the bus before a SYNC...
SPIN_S = 0.0003                 # ...and the last stretch before it, polled without sleeping (sleep-then-spin),
SPIN_FRACTION = 0.25            # at most this share of the period (a SCHED_FIFO task busy 95 % of a second is throttled)
log = logging.getLogger(__name__)


class LockstepTimeout(RuntimeError):
    """A lockstep participant did not report a tick done."""


@dataclass
class RealtimeReport:
    ticks: int = 0
    overruns: int = 0
    late_done: int = 0
    collections: int = 0       # young-generation collections run in the slack between ticks
    lateness_s: list[float] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)

    def overrun(self, tick: int, lateness_s: float, cause: str) -> None:
        self.overruns += 1
        if len(self.events) < MAX_OVERRUN_EVENTS:
            self.events.append({"tick": tick, "lateness_ms": round(lateness_s * 1e3, 3), "cause": cause})
            log.warning("real time: overrun at tick %d (SYNC %.3f ms late): %s", tick, lateness_s * 1e3, cause)

    def summary(self) -> dict:
        lat = sorted(self.lateness_s)

        def pct(p: float) -> float:
            return lat[min(len(lat) - 1, int(p * (len(lat) - 1) + 0.5))] * 1e3 if lat else 0.0

        return {"ticks": self.ticks, "overruns": self.overruns, "late_tick_done": self.late_done,
                "gc_collections": self.collections,
                "lateness_ms_p50": pct(0.50), "lateness_ms_p99": pct(0.99),
                "lateness_ms_max": (lat[-1] * 1e3 if lat else 0.0), "overrun_events": self.events}


class TimeMaster:
    """Sends SYNC and listens for the participants' TICK_DONE frames."""

    def __init__(self, bus: can.BusABC, catalogue: Catalogue, participants: list[str],
                 timeout_s: float = 2.0, secoc_config: secoc.SecOcConfig | None = None) -> None:
        self.bus = bus
        self.timeout_s = timeout_s
        self.rejects: Counter = Counter()
        self.secoc = secoc_config
        self._sync = Transmitter(catalogue.by_id[SYNC_ID])
        self._sync_mac = secoc.time_sender(catalogue, "SYNC", secoc_config)
        self._done: dict[int, int] = {catalogue[name].frame_id: -1 for name in participants}
        self._names = {catalogue[name].frame_id: name for name in participants}
        # received frame id -> (participant's TICK_DONE id, decode, length, TICK getter, MAC check or None)
        verifier = None if secoc_config is None else secoc.Verifier(secoc_config)
        self._routes: dict[int, tuple] = {}
        for name in participants:
            plain = catalogue[name]
            spec = plain if secoc_config is None else secoc.time_twin(catalogue, plain)
            self._routes[spec.frame_id] = (plain.frame_id, spec.decode, spec.length, spec.getter("TICK"),
                                           None if verifier is None else verifier.tick_done_authentic)
        if isinstance(bus, LockstepBus):   # delivery-time acceptance filter; elsewhere recv(0) could
            bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in self._routes])
            bus.time_master = True         # the TICK_DONE frames at once (bus/arbitration.py)
        self._send_sync = getattr(bus, "send_sync", bus.send)   # ends the tick on a modelled bus
        self.tick = -1

    def send_sync(self, tick: int) -> None:
        self.tick = tick
        if self._sync_mac is not None:     # its cryptographic PDU first, in the tick it ends (bus/secoc.py)
            self.bus.send(self._sync_mac.frame_with_counter(tick))
        self._send_sync(self._sync.frame_with_counter(tick))

    def restart_at(self, tick: int) -> None:
        """A master that restarted and resumes at ``tick`` (then ``run_lockstep(tick, ...)``): without
        SecOC it first sends the ``RESYNC_FRAMES - 1`` SYNCs before ``tick``, which the receivers
        need in a row to follow a jump (bus/integrity.py), without waiting for them (they do not
        run those ticks); with SecOC its authenticated SYNC(tick) is followed at once."""
        if self.secoc is None:
            for t in range(tick - RESYNC_FRAMES + 1, tick):
                self.send_sync(t & 0xFFFFFFFF)

    def collect(self, timeout: float = 0.0) -> int:
        """Read frames (waiting up to ``timeout`` for the first); returns how many."""
        n = 0
        routes = self._routes
        msg = self.bus.recv(timeout)
        while msg is not None:
            n += 1
            route = routes.get(msg.arbitration_id)
            if route is not None and not msg.is_extended_id:
                self._tick_done(route, msg)
            msg = self.bus.recv(0)
        return n

    def _tick_done(self, route: tuple, msg: can.Message) -> None:
        """A participant's TICK_DONE (module docstring): taken, or counted with its reason."""
        plain_id, decode, length, tick_of, authentic = route
        data = bytes(msg.data)
        fields = decode(data)
        if msg.is_remote_frame or msg.is_error_frame or msg.is_fd or msg.dlc != length or fields.__class__ is not tuple:
            self.rejects["wrong_length" if fields == 1 or msg.dlc != length else "bad_crc"] += 1
            return
        tick, done = tick_of(fields), self._done[plain_id]
        if tick == done:
            self.rejects["counter_repeated"] += 1
        elif tick > self.tick or tick < done:
            self.rejects["tick_out_of_window"] += 1
        elif authentic is not None and not authentic(plain_id, data):
            self.rejects["bad_mac"] += 1
        else:
            self._done[plain_id] = tick

    def _all_done(self, tick: int) -> bool:
        for done in self._done.values():
            if done < tick:
                return False
        return True

    def lockstep_tick(self, tick: int, pump: Pump | None = None, wait: Wait | None = None) -> None:
        """Send SYNC(tick) and return when every participant reported it done.

        ``pump`` alone: every participant runs inside it (one process). ``pump`` and ``wait``: some
        run in other processes; when a pump moved nothing, ``wait(max_s)`` blocks until a bus has
        input, until ``timeout_s``. Neither: the participants are all elsewhere.
        """
        self.send_sync(tick)
        if pump is not None and wait is not None:
            self._wait_remote(tick, pump, wait)
            return
        if pump is not None:                  # in process: the participants run inside pump()
            while True:
                moved = pump()
                self.collect(0.0)
                if self._all_done(tick):
                    return
                if moved == 0:
                    raise LockstepTimeout(f"lockstep: no {self._silent(tick)} for tick {tick} "
                                          "(in-process nodes ran and did not report it)")
        deadline = time.monotonic() + self.timeout_s
        while not self._all_done(tick):
            if time.monotonic() > deadline:
                raise LockstepTimeout(f"lockstep: no {self._silent(tick)} for tick {tick} "
                                      f"within {self.timeout_s} s")
            self.collect(min(0.05, self.timeout_s))

    def _wait_remote(self, tick: int, pump: Pump, wait: Wait) -> None:
        deadline = time.monotonic() + self.timeout_s
        while True:
            moved = pump() + self.collect(0.0)
            if self._all_done(tick):
                return
            if moved == 0:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise LockstepTimeout(f"lockstep: no {self._silent(tick)} for tick {tick} "
                                          f"within {self.timeout_s} s")
                wait(min(remaining, REMOTE_WAIT_SLICE_S))

    def _silent(self, tick: int) -> str:
        return ", ".join(self._names[i] for i, d in self._done.items() if d < tick)

    def end_run(self) -> None:
        """After the last tick: a bus that models arbitration delivers that tick's frames."""
        end_tick = getattr(self.bus, "end_tick", None)
        if end_tick is not None:
            end_tick()

    def run_lockstep(self, first_tick: int, n_ticks: int, pump: Pump | None = None,
                     on_tick: Callable[[int], None] | None = None, wait: Wait | None = None) -> None:
        for tick in range(first_tick, first_tick + n_ticks):
            self.lockstep_tick(tick, pump, wait)
            if on_tick is not None:
                on_tick(tick)
        self.end_run()

    def run_realtime(self, first_tick: int, n_ticks: int, speed: float = 1.0, pump: Pump | None = None,
                     on_tick: Callable[[int], None] | None = None, busy_wait: bool = False) -> RealtimeReport:
        """Pace SYNC by the wall clock (``speed`` simulated seconds per wall second).

        Between ticks the master polls and sleeps ``POLL_SLEEP_S`` at a time until ``SPIN_S`` before
        the SYNC is due (at most ``SPIN_FRACTION`` of the period), then polls without sleeping
        (sleep-then-spin: a wake-up a little late still lands before the deadline); ``busy_wait``
        never sleeps (one core at 100 %; under SCHED_FIFO the kernel's real-time throttling,
        ``sched_rt_runtime_us`` 950000 of 1000000, then stops the process ~50 ms a second). At normal
        priority a sleep can wake up several ms late on a busy or virtual machine (measured here: 34
        wake-ups more than 3 ms late in a minute, up to 13.6 ms); under SCHED_FIFO (``--priority``,
        tools/realtime_priority.py) sleep-then-spin held a p99 lateness of 0.0065 ms.

        The garbage collector is taken off the clock: what exists at the start is frozen out of
        collections, automatic collection is off, and the young generations (0 and 1) are
        collected every ``GC_EVERY_TICKS`` ticks in the slack before a SYNC, when at least
        ``GC_SLACK_FRACTION`` of the period is left (else at the next tick that has it). The old
        generation is not collected during the run: the cyclic garbage it could free is small
        (no cycles are made per tick), while a full collection over a run's growing tables is what
        stalled the process for tens of ms."""
        if not speed > 0:
            raise ValueError(f"speed factor must be > 0, got {speed}")
        period = TICK_S / speed
        report = RealtimeReport()
        gc.collect()
        gc.freeze()              # what exists now (the whole set-up) is left out of later collections
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            self._paced(first_tick, n_ticks, period, report, pump, on_tick, busy_wait)
            self.end_run()
        finally:
            if was_enabled:
                gc.enable()
            gc.unfreeze()
        return report

    def _paced(self, first_tick: int, n_ticks: int, period: float, report: RealtimeReport,
               pump: Pump | None, on_tick: Callable[[int], None] | None, busy_wait: bool) -> None:
        t0 = time.perf_counter()
        spin = min(SPIN_S, SPIN_FRACTION * period)
        gc_due = GC_EVERY_TICKS
        for i in range(n_ticks):
            tick = first_tick + i
            deadline = t0 + i * period
            gc_due -= 1
            if gc_due <= 0 and deadline - time.perf_counter() > GC_SLACK_FRACTION * period:
                gc.collect(1)
                report.collections += 1
                gc_due = GC_EVERY_TICKS
            while (now := time.perf_counter()) < deadline:
                if pump is not None:
                    pump()
                self.collect(0.0)
                if not busy_wait:
                    remaining = deadline - time.perf_counter() - spin
                    if remaining > 0:
                        time.sleep(min(remaining, POLL_SLEEP_S))
            lateness = now - deadline
            late = [] if i == 0 else [self._names[k] for k, d in self._done.items() if d < tick - 1]
            if late:
                report.late_done += 1
            self.send_sync(tick)
            report.lateness_s.append(lateness)
            report.ticks += 1
            if lateness > period or late:
                report.overrun(tick, lateness, (f"{', '.join(late)} of tick {tick - 1} not in" if late
                                                else f"SYNC more than one tick ({period * 1e3:.3f} ms) late"))
            if pump is not None:
                pump()
            self.collect(0.0)
            if on_tick is not None:
                on_tick(tick)
