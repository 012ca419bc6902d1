"""Sending side of a frame: owns the alive counter, packs raw fields, builds the frame."""
from __future__ import annotations

from bus.catalogue import FrameSpec
from bus.frame import Frame


class Transmitter:
    """One frame id sent by one node. ``frame(*payload)`` increments the alive counter."""

    __slots__ = ("spec", "counter", "_pack", "_id", "_modulo")

    def __init__(self, spec: FrameSpec) -> None:
        self.spec = spec
        self.counter = 0
        self._pack = spec.pack_c
        self._id = spec.frame_id
        self._modulo = spec.counter_modulo

    def frame(self, *payload: int) -> Frame:
        """Next frame with ``payload`` (raw fields in DBC order, counter and CRC excluded)."""
        self.counter = c = (self.counter + 1) % self._modulo
        return Frame(self._id, self._pack(c, *payload))

    def frame_with_counter(self, counter: int, *payload: int) -> Frame:
        """A frame whose counter is given (SYNC and tick-done carry the tick itself)."""
        self.counter = c = counter % self._modulo
        return Frame(self._id, self._pack(c, *payload))
