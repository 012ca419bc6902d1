"""A babbling idiot: a node that floods one identifier with 8-byte frames on every SYNC (the fault a
CAN bus arbitrates against: lower identifiers still win; bus/fault_injector.py injects the others)."""
from __future__ import annotations

import can


class Babbler:
    """Sends ``per_tick`` frames of id ``frame_id`` (data 0xFF x 8) on every SYNC; subscribes to nothing."""

    def __init__(self, frame_id: int, per_tick: int) -> None:
        if isinstance(frame_id, bool) or not isinstance(frame_id, int) or not 0 <= frame_id <= 0x7FF:
            raise ValueError(f"babbler frame_id: {frame_id!r}, expected an 11-bit identifier 0 .. 0x7FF")
        if isinstance(per_tick, bool) or not isinstance(per_tick, int) or per_tick < 1:
            raise ValueError(f"babbler per_tick: {per_tick!r}, expected an integer >= 1")
        self.name = f"BABBLER_{frame_id:03X}"
        self.msg = can.Message(arbitration_id=frame_id, data=b"\xff" * 8, is_extended_id=False)
        self.per_tick = per_tick

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        for _ in range(self.per_tick):
            send(self.msg)
