"""`lockstep`: a python-can bus for one process, made for the lockstep hot path.

Same contract as python-can's `virtual` interface (every bus on a channel receives what the
others send, in send order, never its own unless ``receive_own_messages``), minus what
lockstep does not need: no deep copy per receiver (a received frame is shared and must be
treated as read-only, which every receiver here does), no thread-safe queue. It is registered
as the python-can interface ``lockstep`` (pyproject entry point), so
``can.Bus(interface="lockstep", channel="adcs")`` selects it like any other interface.

Filters that are all exact 11-bit ids (mask 0x7FF) are applied at delivery, like a CAN
controller's acceptance filter, so a listener that wants two frames never sees the rest.

Arbitration (bus/arbitration.py): opened with ``arbitration=True`` and ``bitrate`` (python-can's own
argument), every bus of the channel shares one Arbiter, in bus/contract.py's ticks. Frames sent in
a tick are then held and delivered when the time master ends the tick (``send_sync``: the next
SYNC), the ones that won arbitration within the tick's bits, in the order they were sent (so a
run whose ticks never overflow gives every listener the frames in the same order as without the
model, and the same bus log); the rest wait. A TICK_DONE reaches the time master's bus (``time_master``) at once, which
lockstep needs to end the tick, and every other listener in its place. What a bus sends to its own
host's nodes goes through the model too: ``set_echo`` hands each of its frames back as it is
delivered (bus/host.py). Without ``arbitration`` the bus delivers at once, as before.
On the hot path a classic frame is held by three appends to the Arbiter's open-tick lists (its
``queue`` contract) with the tuple of its deliveries (the peers' queues, then the echo) cached per
id, and delivered by running that tuple.

Single-threaded use only: ``recv(timeout)`` returns None at once when nothing is queued,
because in lockstep nobody else could send while this thread waits. Measured against
`virtual` by ``adcs bench``.
"""
from __future__ import annotations

from collections import deque
from typing import Any, Callable

import can

from bus.arbitration import TX_BACKLOG_FRAMES, Arbiter, tick_done_ids

_channels: dict[Any, list["LockstepBus"]] = {}
_arbiters: dict[Any, Arbiter] = {}


def _handshake_ids() -> frozenset[int]:
    from bus.catalogue import default_catalogue
    return tick_done_ids(default_catalogue())


class LockstepBus(can.BusABC):
    """In-process bus; frames are delivered by reference into each peer's deque."""

    def __init__(self, channel: Any = "adcs", receive_own_messages: bool = False, bitrate: int | None = None,
                 arbitration: bool = False, tx_backlog_frames: int = TX_BACKLOG_FRAMES, **kwargs: Any) -> None:
        """``arbitration`` at ``bitrate`` (bit/s): the channel's arbitration model (module docstring);
        ``tx_backlog_frames``: frames per id that may wait into the next tick."""
        self._accept: frozenset[int] | None = None
        self._targets: dict[int, tuple] = {}     # frame id -> the peers' queue appends (a cache)
        self._held: dict[int, tuple] = {}        # arbitrated: frame id -> (at once, in place then echo)
        self._plain: dict[int, tuple] = {}       # ...the ids of these with nobody at once -> in place
        self.time_master = False                 # takes the TICK_DONE frames at once
        self._echo: Callable[[can.Message], None] | None = None
        self._echo_ids: frozenset[int] = frozenset()
        super().__init__(channel=channel, **kwargs)
        self.arbiter: Arbiter | None = _arbiters.get(channel)
        if arbitration:
            if bitrate is None:
                raise ValueError(f"lockstep channel {channel!r}: arbitration needs a bitrate (bit/s)")
            if self.arbiter is None:
                self.arbiter = _arbiters[channel] = Arbiter(int(bitrate), _handshake_ids(), tx_backlog_frames)
            elif self.arbiter.bitrate != int(bitrate):
                raise ValueError(f"lockstep channel {channel!r} is modelled at {self.arbiter.bitrate} bit/s; "
                                 f"a bus at {bitrate} bit/s joined it")
        if self.arbiter is not None:             # Arbiter.queue of a classic frame, as three appends
            self._queue_id = self.arbiter.pending_ids.append
            self._queue_data = self.arbiter.pending_datas.append
            self._queue_item = self.arbiter.pending_items.append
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
            peer._held.clear()
            peer._plain.clear()

    def set_echo(self, echo: Callable[[can.Message], None] | None, ids: frozenset[int] = frozenset()) -> None:
        """Hand this bus's own frames of ``ids`` to ``echo`` when the model delivers them."""
        self._echo, self._echo_ids = echo, frozenset(ids)
        self._held.clear()
        self._plain.clear()

    def _held_of(self, frame_id: int) -> tuple:
        targets = self._targets.get(frame_id)
        if targets is None:
            targets = self._targets_of(frame_id)
        if frame_id in self.arbiter.exempt:
            at_once = tuple(p._queue.append for p in self._peers if p.time_master and p._queue.append in targets)
            in_place = tuple(a for a in targets if a not in at_once)
        else:
            at_once, in_place = (), targets
        if self._echo is not None and frame_id in self._echo_ids:
            in_place += (self._echo,)               # our own host's nodes, after the peers
        held = self._held[frame_id] = (at_once, in_place)
        if not at_once:
            self._plain[frame_id] = in_place
        return held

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
        if self.arbiter is not None:
            data = msg.data
            if msg.is_extended_id or msg.is_remote_frame or msg.is_fd or len(data) > 8:
                self._hold_unmodelled(msg)
                return
            in_place = self._plain.get(msg.arbitration_id)
            if in_place is None:                     # a TICK_DONE (or the first frame of its id)
                at_once, in_place = self._held.get(msg.arbitration_id) or self._held_of(msg.arbitration_id)
                for append in at_once:
                    append(msg)
            self._queue_id(msg.arbitration_id)       # Arbiter.queue (a TICK_DONE is exempt by its id)
            self._queue_data(data)
            self._queue_item((msg, in_place))
            return
        targets = self._targets.get(msg.arbitration_id)
        if targets is None:
            targets = self._targets_of(msg.arbitration_id)
        for append in targets:
            append(msg)

    def _hold_unmodelled(self, msg: can.Message) -> None:
        """An extended, remote, FD or long frame: through the model as exempt (its first 8 bytes)."""
        at_once, in_place = self._held.get(msg.arbitration_id) or self._held_of(msg.arbitration_id)
        for append in at_once:
            append(msg)
        self.arbiter.queue(msg.arbitration_id & 0x7FF, bytes(msg.data[:8]), (msg, in_place), True)

    def end_tick(self) -> None:
        """End the open tick: deliver what won arbitration in it (the end of a run, or before a SYNC)."""
        if not self._open:
            raise can.CanOperationError("Cannot operate on a closed bus")
        if self.arbiter is None:
            return
        for frame, deliver in self.arbiter.end_tick():
            for append in deliver:
                append(frame)

    def send_sync(self, msg: can.Message) -> None:
        """The time master's SYNC: ends the open tick (its frames delivered as arbitrated), then
        goes out at once and opens the next tick. Without the model, ``send``."""
        arbiter = self.arbiter
        if arbiter is None:
            self.send(msg)
            return
        self.end_tick()
        arbiter.open_tick(msg.arbitration_id, msg.data)
        targets = self._targets.get(msg.arbitration_id)
        for append in (self._targets_of(msg.arbitration_id) if targets is None else targets):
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
                _arbiters.pop(self.channel_id, None)
        super().shutdown()
