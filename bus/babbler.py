"""A babbling idiot: a node that floods one identifier with 8-byte frames on every SYNC (the fault a
CAN bus arbitrates against: lower identifiers still win; bus/fault_injector.py injects the others),
for the whole run or from ``from_tick`` until before ``until_tick`` (a jam that ends)."""
from __future__ import annotations

import can


class Babbler:
    """Sends ``per_tick`` frames of id ``frame_id`` (data 0xFF x 8) on every SYNC in
    [``from_tick``, ``until_tick``) (None: to the end); subscribes to nothing."""

    def __init__(self, frame_id: int, per_tick: int, from_tick: int = 0, until_tick: int | None = None) -> None:
        if isinstance(frame_id, bool) or not isinstance(frame_id, int) or not 0 <= frame_id <= 0x7FF:
            raise ValueError(f"babbler frame_id: {frame_id!r}, expected an 11-bit identifier 0 .. 0x7FF")
        if isinstance(per_tick, bool) or not isinstance(per_tick, int) or per_tick < 1:
            raise ValueError(f"babbler per_tick: {per_tick!r}, expected an integer >= 1")
        if isinstance(from_tick, bool) or not isinstance(from_tick, int) or from_tick < 0 or \
                (until_tick is not None and (not isinstance(until_tick, int) or until_tick <= from_tick)):
            raise ValueError(f"babbler ticks: from {from_tick!r} until {until_tick!r}, expected integers "
                             "0 <= from_tick < until_tick (or until_tick None)")
        self.name = f"BABBLER_{frame_id:03X}"
        self.msg = can.Message(arbitration_id=frame_id, data=b"\xff" * 8, is_extended_id=False)
        self.per_tick = per_tick
        self.from_tick, self.until_tick = from_tick, until_tick

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        if tick < self.from_tick or (self.until_tick is not None and tick >= self.until_tick):
            return
        for _ in range(self.per_tick):
            send(self.msg)
