"""A python-can bus that misbehaves on purpose: it wraps any bus and drops, corrupts, duplicates,
delays or reorders the frames sent through it, by identifier and probability, from its own seeded
generator (so a faulty run is as repeatable as a clean one).

    drop       the frame never reaches the bus
    corrupt    one random data bit flipped (a copy is sent; the sender's frame is untouched)
    duplicate  the frame is sent twice
    delay      held back and sent after ``hold`` later frames (it arrives late, out of turn)
    reorder    swapped with the next frame of the same identifier

Receivers see these only through their checks (bus/receiver.py): a lost frame as
``counter_skipped``, a corrupt one as ``bad_crc``, a repeated one as ``counter_repeated``, a late
or swapped one as a counter jump (``counter_skipped``: its counter is behind or ahead of the
stream). Frames of different identifiers carry independent counters, so their relative order is
no fault. Nothing that matters is silent.
"""
from __future__ import annotations

import copy
from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable

import can
import numpy as np

from bus.checks import is_finite_real

KINDS = ("drop", "corrupt", "duplicate", "delay", "reorder")


@dataclass(frozen=True)
class FaultRule:
    kind: str
    probability: float
    ids: frozenset[int] | None = None     # None: every identifier
    hold: int = 3                         # delay: frames sent before the held one goes out

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"fault kind {self.kind!r}, expected one of {', '.join(KINDS)}")
        if not is_finite_real(self.probability, 0.0, 1.0):
            raise ValueError(f"fault probability {self.probability!r}, expected 0 .. 1")
        if not isinstance(self.hold, int) or self.hold < 1:
            raise ValueError(f"fault hold {self.hold!r}, expected an integer >= 1")

    def applies(self, frame_id: int) -> bool:
        return self.ids is None or frame_id in self.ids


class FaultInjectorBus(can.BusABC):
    """Wraps ``bus``; faults apply to what is sent through this wrapper, reception is untouched."""

    def __init__(self, bus: can.BusABC, rules: list[FaultRule], seed: int = 0,
                 echo: Callable[[can.Message], None] | None = None, **kwargs: Any) -> None:
        """``echo``: called with every frame that leaves (after the faults): the sender's own host
        delivers its nodes' frames to its other nodes itself (bus/host.py), so they suffer the same."""
        super().__init__(channel=getattr(bus, "channel_info", "fault injector"), **kwargs)
        self.inner = bus
        self.echo = echo
        self.rules = list(rules)
        self.rng = np.random.default_rng(seed)
        self.injected: Counter = Counter()
        self._delayed: list[list] = []          # [frames still to pass, msg]
        self._swap: dict[int, can.Message] = {}   # reorder: frame held until the next of its id
        self.channel_info = f"fault injector on {getattr(bus, 'channel_info', bus)}"

    def _out(self, msg: can.Message) -> None:
        self._pass(msg)
        for entry in self._delayed:
            entry[0] -= 1
        while self._delayed and self._delayed[0][0] <= 0:
            self._pass(self._delayed.pop(0)[1])

    def _pass(self, msg: can.Message) -> None:
        self.inner.send(msg)
        if self.echo is not None:
            self.echo(msg)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        held = self._swap.pop(msg.arbitration_id, None)
        if held is not None:
            self._out(msg)
            self._out(held)
            return
        for rule in self.rules:
            if not rule.applies(msg.arbitration_id) or self.rng.random() >= rule.probability:
                continue
            self.injected[rule.kind] += 1
            if rule.kind == "drop":
                return
            if rule.kind == "corrupt" and len(msg.data):
                msg = copy.copy(msg)
                data = bytearray(msg.data)
                bit = int(self.rng.integers(len(data) * 8))
                data[bit // 8] ^= 1 << (bit % 8)
                msg.data = data
            elif rule.kind == "duplicate":
                self._out(msg)
            elif rule.kind == "delay":
                self._delayed.append([rule.hold, msg])
                return
            elif rule.kind == "reorder":
                self._swap[msg.arbitration_id] = msg
                return
        self._out(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.inner.recv(timeout), False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.inner.recv(timeout)

    def shutdown(self) -> None:
        self.inner.shutdown()
        super().shutdown()
