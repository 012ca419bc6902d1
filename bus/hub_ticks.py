"""The hub's ticks: each channel's frames grouped into lockstep ticks on the arbitration model.

The rules are bus/socketcand_hub.py's (its docstring, "Arbitration"): once a channel carries a valid
SYNC (the receivers' check) it gets an :class:`bus.arbitration.Arbiter`; each valid SYNC ends the
open tick, whose frames that won arbitration go out grouped by sender in ``HOST_ORDER`` and in queue
order within a sender; a TICK_DONE goes to the time master at once and to the others in its place; a
tick that sees no new frame for ``IDLE_END_S`` is ended once every host's TICK_DONE for it is in; a
channel stops being modelled when its time master leaves, and its model is retired (its summary
kept) when its last client leaves.  At most ``max_held_frames`` frames wait per channel.
"""
from __future__ import annotations

import asyncio
import time
from typing import TYPE_CHECKING, Callable

from bus.arbitration import Arbiter, tick_done_ids
from bus.frame import Frame
from bus.nodes import SYNC_ID
from bus.receiver import Receiver

from bus.hub_session import HOST_ORDER

if TYPE_CHECKING:
    from bus.catalogue import Catalogue
    from bus.hub_session import HubClient
    from bus.hub_stats import HubStats

IDLE_END_S = 0.05               # a tick holding frames that sees nothing new this long is ended (a run's end)

#: ``deliver(sender, line, already=None, only=None)``: bus/hub_channels.py ``HubChannels.deliver``.
Deliver = Callable[..., None]


class HubTicks:
    """The tick state of every channel of one hub, and the frames it holds."""

    def __init__(self, bitrate: int, backlog_frames: int, cat: Catalogue, max_held_frames: int, deliver: Deliver,
                 stats: HubStats, log: Callable[[str], None]) -> None:
        """``bitrate``, ``backlog_frames``: each channel's :class:`Arbiter`; ``cat`` names the time
        frames and checks the SYNCs."""
        self._bitrate, self._backlog_frames = bitrate, backlog_frames
        self.max_held_frames = max_held_frames
        self._deliver, self._stats, self._log = deliver, stats, log
        self._cat = cat
        self._handshake = tick_done_ids(cat)
        self._rank = {cat[name].frame_id: i for i, name in enumerate(HOST_ORDER)}
        self._sync_spec = cat.by_id[SYNC_ID]
        self.arbiters: dict[str, Arbiter] = {}              # channel -> its model, once it had SYNCs
        self.retired: dict[str, dict] = {}                  # channel -> its model's summary, once it emptied
        self._sync_checks: dict[str, object] = {}
        self._sync_sender: dict[str, HubClient] = {}
        self._last_queued: dict[str, float] = {}           # channel -> when it last held a new frame
        self._hosts: dict[str, set[int]] = {}              # channel -> the TICK_DONE ids seen on it
        self._tick_done: dict[str, set[int]] = {}          # channel -> those in the open tick
        self._idle_timers: dict[str, asyncio.TimerHandle] = {}

    def offer(self, sender: HubClient, can_id: bytes, data: bytes, line: bytes) -> bool:
        """A valid frame from ``sender`` (its ``ID `` and data hex, its ``< frame >`` line): True when
        the model took it (held in the tick, dropped at the bound, or a TICK_DONE sent to the time
        master), False when it goes to every client at once (a SYNC, or the channel not modelled)."""
        channel = sender.channel
        frame_id, payload = int(can_id, 16), bytes.fromhex(data.decode("ascii"))
        if frame_id == SYNC_ID and len(can_id) == 4 and self._is_next_sync(channel, payload):
            self._end_tick(channel)
            self._tick_done[channel] = set()
            self._sync_sender[channel] = sender
            self.arbiters[channel].open_tick(frame_id, payload)
            return False
        if channel not in self._sync_sender:
            return False
        stats = self._stats
        exempt = frame_id in self._handshake and len(can_id) == 4
        if self.arbiters[channel].held() >= self.max_held_frames:
            stats.held_dropped += 1
            if stats.held_dropped == 1 or stats.held_dropped % 100_000 == 0:
                self._log(f"channel {channel}: {self.max_held_frames} frames held in its tick, frames "
                          f"dropped ({stats.held_dropped} so far)")
            return True
        self.arbiters[channel].queue(frame_id & 0x7FF, payload, (sender, line, exempt), exempt)
        self._last_queued[channel] = time.monotonic()
        if channel not in self._idle_timers:
            self._idle_timers[channel] = asyncio.get_running_loop().call_later(IDLE_END_S, self._idle_check, channel)
        if not exempt:
            return True
        sender.rank, sender.done_id = self._rank.get(frame_id, sender.rank), frame_id
        self._hosts.setdefault(channel, set()).add(frame_id)
        self._tick_done.setdefault(channel, set()).add(frame_id)
        self._deliver(sender, line, only=self._sync_sender[channel])   # a TICK_DONE: to the time
        return True                                  # master at once, to the others in its place in the tick

    def master_left(self, client: HubClient) -> None:
        """``client`` leaves (still on its channel): if it sent the SYNCs, its open tick is delivered
        and the channel is not modelled until a SYNC again."""
        if self._sync_sender.get(client.channel) is client:
            self._end_tick(client.channel)
            del self._sync_sender[client.channel]
            self._sync_checks.pop(client.channel, None)

    def host_left(self, client: HubClient, channel_empty: bool) -> None:
        """``client`` left its channel: a host gone is not waited for; an empty channel's model is
        let go of (nobody left to deliver to), its figures kept in ``retired``."""
        self._hosts.get(client.channel, set()).discard(client.done_id)
        if channel_empty and client.channel in self.arbiters:
            arbiter = self.arbiters.pop(client.channel)
            self.retired[client.channel] = arbiter.summary()
            self._sync_checks.pop(client.channel, None)

    def _is_next_sync(self, channel: str, payload: bytes) -> bool:
        """A SYNC that passes the receivers' checks on this channel (it then ends the tick)."""
        check = self._sync_checks.get(channel)
        if check is None:
            check = self._sync_checks[channel] = Receiver(self._cat).checker(self._sync_spec)
        if check(Frame(SYNC_ID, payload)) is None:
            return False
        if channel not in self.arbiters:
            self.arbiters[channel] = Arbiter(self._bitrate, self._handshake, self._backlog_frames)
        return True

    def _idle_check(self, channel: str) -> None:
        left = self._last_queued.get(channel, 0.0) + IDLE_END_S - time.monotonic()
        if left > 0 and channel in self._sync_sender:
            self._idle_timers[channel] = asyncio.get_running_loop().call_later(left, self._idle_check, channel)
            return
        self._idle_timers.pop(channel, None)
        if channel in self._sync_sender and not self._hosts_done(channel):
            return            # a host still works on the tick (a slow process, not a run's end): wait for it
        self._end_tick(channel)

    def _hosts_done(self, channel: str) -> bool:
        """Every host that ever ended a tick on the channel ended the open one (its TICK_DONE is in)."""
        return self._tick_done.get(channel, set()) >= self._hosts.get(channel, set())

    def _end_tick(self, channel: str) -> None:
        arbiter = self.arbiters.get(channel)
        if arbiter is None:
            return
        items = [item for item in arbiter.end_tick() if item is not None]
        items.sort(key=lambda item: item[0].rank)            # stable: queue order within a sender
        master = self._sync_sender.get(channel)
        for sender, line, exempt in items:
            self._deliver(sender, line, master if exempt else None)


__all__ = ["IDLE_END_S", "HubTicks"]
