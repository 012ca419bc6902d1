"""Sending side of a frame: owns the alive counter; its ``frame`` functions are generated from the
DBC for this frame (bus/catalogue.py), so a node's frame is one call: counter, pack, CRC, Frame."""
from __future__ import annotations

from typing import Callable

from bus.catalogue import FrameSpec
from bus.frame import Frame


class Transmitter:
    """One frame id sent by one node.

    ``frame(*payload)``: the next frame with ``payload`` (raw fields in DBC order, counter and CRC
    excluded); increments the alive counter. ``frame_with_counter(counter, *payload)``: a frame
    whose counter is given (SYNC and tick-done carry the tick itself)."""

    __slots__ = ("spec", "counter", "frame", "frame_with_counter")

    def __init__(self, spec: FrameSpec) -> None:
        self.spec = spec
        self.counter = 0
        self.frame: Callable[..., Frame] = spec.make_frame(self)
        self.frame_with_counter: Callable[..., Frame] = spec.make_frame_with_counter(self)


def heartbeat_transmitter(spec: FrameSpec) -> Transmitter:
    """The sender of a heartbeat frame HB_<node>: its payload must be ``STATE`` alone (the CANopen NMT
    state, bus/contract.py ``HB_*``), which every node sends as ``frame(HB_OPERATIONAL)``."""
    spec.expect_payload("STATE")
    return Transmitter(spec)
