"""`lockstep`: a python-can bus for one process, made for the lockstep hot path.

Same contract as python-can's `virtual` interface (every bus on a channel receives what the
others send, in send order, never its own unless ``receive_own_messages``), minus what
lockstep does not need: no deep copy per receiver (a received frame is shared and must be
treated as read-only, which every receiver here does), no thread-safe queue. It is registered
as the python-can interface ``lockstep`` (pyproject entry point), so
``can.Bus(interface="lockstep", channel="adcs")`` selects it like any other interface.

Filters that are all exact 11-bit ids (mask 0x7FF) are applied at delivery, like a CAN
controller's acceptance filter, so a listener that wants two frames never sees the rest.

Single-threaded use only: ``recv(timeout)`` returns None at once when nothing is queued,
because in lockstep nobody else could send while this thread waits. Measured against
`virtual` by ``adcs bench``.
"""
from __future__ import annotations

from collections import deque
from typing import Any

import can

_channels: dict[Any, list["LockstepBus"]] = {}


class LockstepBus(can.BusABC):
    """In-process bus; frames are delivered by reference into each peer's deque."""

    def __init__(self, channel: Any = "adcs", receive_own_messages: bool = False, **kwargs: Any) -> None:
        self._accept: frozenset[int] | None = None
        self._targets: dict[int, tuple] = {}     # frame id -> the peers' queue appends (a cache)
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"lockstep channel {channel!r}"
        self.channel_id = channel
        self.receive_own_messages = receive_own_messages
        self._queue: deque[can.Message] = deque()
        self._peers = _channels.setdefault(channel, [])
        self._peers.append(self)
        self._open = True
        self._changed()

    def _changed(self) -> None:
        """A peer joined, left or changed its filters: every sender recomputes its targets."""
        for peer in getattr(self, "_peers", ()):
            peer._targets.clear()

    def _targets_of(self, frame_id: int) -> tuple:
        targets = tuple(peer._queue.append for peer in self._peers
                        if (peer is not self or self.receive_own_messages)
                        and (peer._accept is None or frame_id in peer._accept))
        self._targets[frame_id] = targets
        return targets

    def _apply_filters(self, filters) -> None:
        """Exact-id filters become a delivery set (and no software filtering is left to do)."""
        exact = filters is not None and all(
            f.get("can_mask") == 0x7FF and not f.get("extended", False) for f in filters)
        self._accept = frozenset(f["can_id"] for f in filters) if exact else None
        if exact:
            self._filters = None
        self._changed()

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        targets = self._targets.get(msg.arbitration_id)
        if targets is None:
            targets = self._targets_of(msg.arbitration_id)
        for append in targets:
            append(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        return (self._queue.popleft() if self._queue else None), False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """Next frame or None; filters set with ``set_filters`` apply as in BusABC."""
        if self._filters is None:
            if not self._open:
                raise can.CanOperationError("Cannot operate on a closed bus")
            return self._queue.popleft() if self._queue else None
        return super().recv(timeout=0)

    def drain(self) -> list[can.Message]:
        """Every frame waiting, at once (an extension for listeners that take everything)."""
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        out = list(self._queue)
        self._queue.clear()
        return out

    def shutdown(self) -> None:
        if self._open:
            self._open = False
            if self in self._peers:
                self._peers.remove(self)
                self._changed()
            if not self._peers:
                _channels.pop(self.channel_id, None)
        super().shutdown()
