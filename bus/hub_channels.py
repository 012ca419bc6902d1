"""The hub's channels: who is on each, and the delivery of a frame line to them within the flood limits.

A line goes to every client on the sender's channel but the sender (a CAN controller does not
receive its own frames), in the order the hub calls :meth:`HubChannels.deliver`.  Bounds
(bus/socketcand_hub.py's docstring): a client in its handshake pause has up to ``JOIN_HOLD_FRAMES``
lines held for it; a client with more than ``max_backlog_bytes`` of unsent output loses the line,
counted (``dropped``) and logged when it starts and when it stops; a client disconnecting loses it,
counted (``to_leaving``).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from bus.hub_session import HubClient
    from bus.hub_stats import HubStats

JOIN_HOLD_FRAMES = 4096         # frames held for a client in its handshake pause (a full bus sends ~400 in it)


class HubChannels:
    """Channel name -> its clients in raw mode, in the order they joined."""

    def __init__(self, max_backlog_bytes: int, stats: HubStats, log: Callable[[str], None]) -> None:
        self.max_backlog_bytes = max_backlog_bytes
        self._stats, self._log = stats, log
        self.clients: dict[str, list[HubClient]] = {}

    def join(self, client: HubClient) -> None:
        """``client`` is on its channel from now; what it is sent until ``client.joining`` is None is held."""
        client.joining = []
        self.clients.setdefault(client.channel, []).append(client)

    def leave(self, client: HubClient) -> bool:
        """``client`` is off its channel; True when the channel has nobody left."""
        others = self.clients[client.channel]
        others.remove(client)
        return not others

    def deliver(self, sender: HubClient, line: bytes, already: HubClient | None = None,
                only: HubClient | None = None) -> None:
        """To every client on the sender's channel (or ``only``) but the sender and ``already``."""
        stats = self._stats
        for client in self.clients[sender.channel] if only is None else (only,):
            if client is sender or client is already:
                continue
            if client.joining is not None and len(client.joining) < JOIN_HOLD_FRAMES:
                client.joining.append(line)
                stats.frames_out += 1
                continue
            transport = client.writer.transport
            if transport.is_closing():
                stats.to_leaving += 1
                continue
            if transport.get_write_buffer_size() > self.max_backlog_bytes:
                stats.dropped += 1
                client.dropped += 1
                if not client.backlogged:
                    client.backlogged = True
                    self._log(f"{client.name} is not reading: over {self.max_backlog_bytes} bytes waiting, "
                              "frames to it are dropped")
                continue
            if client.backlogged:
                client.backlogged = False
                self._log(f"{client.name} reads again ({client.dropped} frames to it dropped so far)")
            stats.frames_out += 1
            transport.write(line)


__all__ = ["JOIN_HOLD_FRAMES", "HubChannels"]
