"""Frame validation on reception: what is unknown, short, corrupt, stale or out of range is
counted by reason and dropped, never raised (AUTOSAR E2E profile 1 style checks).

Checks, in order, each with its reason key:
    not_classic       extended id, remote or error frame, CAN FD
    unknown_id        id not in the catalogue
    wrong_length      DLC differs from the catalogue's
    bad_crc           CRC-8 over data id and payload does not match
    counter_repeated  alive counter equal to the last accepted one (a repeated frame)
    counter_skipped   alive counter jumped (frames lost, or a stale, replayed or forged frame);
                      the frame is dropped and the sequence kept: the next frame is accepted if it
                      follows the last accepted one (the jump was a one-off) or the dropped one
                      (two in a row: frames were lost or the sender restarted; E2E "WRONGSEQUENCE")
    tick_out_of_window  a time frame (SYNC, TICK_DONE) whose tick is not the next one: stale,
                      replayed, forged or after a loss; dropped; two in a row that follow each
                      other re-synchronise (bus/integrity.py)
    out_of_range      a field outside its DBC [min|max]
With SecOC on (bus/secoc.py; a receiver given its key), for the secured command frames and SYNC:
    unauthenticated   the plain frame of a secured id (no MAC: whoever sent it had no key); a SYNC
                      without the SYNC_MAC of its tick just before it
    stale_freshness   the authenticated frame's freshness is not ahead of the last accepted one
                      within the window (a replay of the newest frame, or too many frames lost); a
                      SYNC whose tick is not ahead of the last one run
    bad_mac           its MAC does not match (a forgery, corruption, or an older frame replayed)
    backoff           not checked: the stream failed too many MACs lately (brute force, bus/secoc.py)
    out_of_step       genuine frames refused while the receiver was out of step, as the stream's
                      sync frame showed later (moved there from bad_mac / stale_freshness)
"""
from __future__ import annotations

from collections import Counter
from typing import Callable

import can

from bus import secoc
from bus.catalogue import Catalogue, FrameSpec

REASONS = ("not_classic", "unknown_id", "wrong_length", "bad_crc",
           "counter_repeated", "counter_skipped", "tick_out_of_window", "out_of_range",
           "unauthenticated", "stale_freshness", "bad_mac", "backoff", "out_of_step")


def total_rejects(per_listener: dict[str, dict[str, int]]) -> dict[str, int]:
    """Reject counts by reason summed over listeners ({listener: {reason: n}})."""
    out: Counter = Counter()
    for counts in per_listener.values():
        out.update(counts)
    return dict(out)


class Receiver:
    """Validates frames for one listener; keeps the last alive counter per frame id.

    With ``secoc`` (the run's key, bus/secoc.py) it verifies the authenticated frames and refuses
    the plain frames they secure; without it, it checks an authenticated frame's layout only (a bus
    monitor's view: it has no key)."""

    def __init__(self, catalogue: Catalogue, rejects: Counter | None = None,
                 secoc_config: secoc.SecOcConfig | None = None) -> None:
        self.catalogue = catalogue
        self.rejects: Counter = rejects if rejects is not None else Counter()
        self.accepted = 0
        self._last_counter: dict[int, int] = {}
        self._pending_tick: dict[int, int] = {}       # the last counter rejected as a jump, per frame id
        self._checks: dict[int, Callable[[can.Message], tuple | None]] = {}
        self.verifier = None if secoc_config is None else secoc.Verifier(secoc_config, self.rejects)
        self._time_checks = {} if self.verifier is None else secoc.make_time_checks(catalogue, self.verifier,
                                                                                  self.rejects)

    def reset_counter(self, frame_id: int) -> None:
        """Forget the last counter of ``frame_id`` (the sender restarted)."""
        self._last_counter.pop(frame_id, None)
        self._pending_tick.pop(frame_id, None)

    def checker(self, spec: FrameSpec) -> Callable[[can.Message], tuple | None]:
        """The check of ``spec``'s frames for this listener: every check above, generated from the
        DBC with the frame's constants (bus/catalogue.py ``make_check``); fields or None."""
        check = self._checks.get(spec.frame_id)
        if check is None:
            check = self._checks[spec.frame_id] = self._make_check(spec)
        return check

    def _make_check(self, spec: FrameSpec) -> Callable[[can.Message], tuple | None]:
        if self.verifier is None:
            return spec.make_check(self)
        if spec.frame_id in self._time_checks:              # SYNC and SYNC_MAC
            return self._time_checks[spec.frame_id]
        if spec.name.startswith(secoc.SYNC_PREFIX):
            return secoc.make_sync_check(self.catalogue, spec, self.verifier, self.rejects)
        if spec.has_mac and spec.name.endswith(secoc.AUTH_SUFFIX) and not secoc.is_time_frame(spec):
            plain = self.catalogue[spec.name[:-len(secoc.AUTH_SUFFIX)]]
            secoc.secured_spec(self.catalogue, plain)       # the pair is checked once, with a clear error
            return secoc.make_check(spec, plain, self.verifier, spec.make_check(self), self.rejects)
        if secoc.secured_spec(self.catalogue, spec) is not None:
            return secoc.refuse_unauthenticated(self.rejects)
        return spec.make_check(self)

    def accept(self, msg: can.Message, spec: FrameSpec | None = None) -> tuple | None:
        """The frame's raw fields if it passes every check, else None with the reason counted."""
        if spec is None:
            if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd:
                self.rejects["not_classic"] += 1
                return None
            spec = self.catalogue.by_id.get(msg.arbitration_id)
            if spec is None:
                self.rejects["unknown_id"] += 1
                return None
        return self.checker(spec)(msg)
