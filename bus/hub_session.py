"""One hub connection: its record, and its conversation in the socketcand protocol subset.

The protocol is bus/socketcand_hub.py's (its docstring): the hub says ``< hi >``; the client sends
``< open CHANNEL >`` and ``< rawmode >`` (each answered ``< ok >``) within ``handshake_timeout_s``,
else it is told ``< error handshake timeout >`` and the conversation ends; in raw mode each
``< send ... >`` goes to the hub's forwarding.  After the last ``< ok >`` the hub pauses
``HANDSHAKE_PAUSE_S`` (python-can's client reads each handshake reply with one recv) and what was sent
to the client meanwhile follows the pause.  A command longer than ``MAX_COMMAND_BYTES``, not starting
with ``<``, empty or unknown is counted (``bad_commands``); an unknown one is answered
``< error unknown command >``.
"""
from __future__ import annotations

import asyncio
import time
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from bus.hub_stats import HubStats

HANDSHAKE_PAUSE_S = 0.02        # after the last < ok >, before the first frame (separate TCP segments)
MAX_COMMAND_BYTES = 256         # a longer command is counted as garbage and skipped
# A tick's frames go out grouped by sender, the groups in the order of the TICK_DONE each sender ends its
# tick with: the order in which one process runs its hosts in a tick (tools/composition/plant_system.py:
# plant, then flight software), so a lockstep pair logs the bus byte for byte as one process does.
# A client's ``rank`` is its place in that order (bus/hub_ticks.py sets it from its TICK_DONE).
HOST_ORDER = ("TICK_DONE_PLANT", "TICK_DONE_OBC")


class HubClient:
    """One connection as the hub's parts see it."""

    __slots__ = ("writer", "channel", "name", "address", "bad_frames", "dropped", "backlogged", "task", "rank",
                 "done_id", "joining")

    def __init__(self, writer: asyncio.StreamWriter, name: str, address: str) -> None:
        self.writer = writer
        self.channel: str | None = None
        self.name = name
        self.address = address
        self.task: asyncio.Task | None = None
        self.bad_frames = 0             # invalid sends from this client
        self.dropped = 0                # frames to this client dropped (its backlog full)
        self.backlogged = False         # dropping now
        self.rank = len(HOST_ORDER)     # its frames' place in a tick: its TICK_DONE's in HOST_ORDER (else last)
        self.done_id: int | None = None  # the TICK_DONE it sends (a host), if any
        self.joining: list[bytes] | None = None   # frames held for it during the handshake pause


class HubSession:
    """The conversation of one connection, from ``< hi >`` until it ends (``raw``: it reached raw mode)."""

    def __init__(self, client: HubClient, reader: asyncio.StreamReader, handshake_timeout_s: float,
                 stats: HubStats, log: Callable[[str], None], forward: Callable[[HubClient, list[str]], None],
                 join: Callable[[HubClient], None]) -> None:
        """``forward(client, words)`` takes a ``send``; ``join(client)`` puts it on its channel."""
        self.client, self.reader = client, reader
        self.handshake_timeout_s = handshake_timeout_s
        self._stats, self._log, self._forward, self._join = stats, log, forward, join
        self.raw = False

    async def run(self) -> None:
        """Until the client closes, overruns the stream limit or misses the handshake deadline
        (ConnectionError, OSError and cancellation reach the caller)."""
        client, reader, writer, stats = self.client, self.reader, self.client.writer, self._stats
        deadline = time.monotonic() + self.handshake_timeout_s
        writer.write(b"< hi >")
        await writer.drain()
        while True:
            try:
                if self.raw:
                    chunk = await reader.readuntil(b">")
                else:
                    chunk = await asyncio.wait_for(reader.readuntil(b">"), max(0.0, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                stats.handshake_timeouts += 1
                self._log(f"{client.name} dropped: no handshake within {self.handshake_timeout_s} s")
                if not writer.transport.is_closing():
                    writer.write(b"< error handshake timeout >")
                return
            except asyncio.IncompleteReadError:
                return                                  # the client closed
            except asyncio.LimitOverrunError:
                stats.bad_commands += 1
                return
            start = chunk.find(b"<")
            if start < 0 or len(chunk) - start > MAX_COMMAND_BYTES:
                stats.bad_commands += 1
                continue
            words = chunk[start + 1:-1].decode("ascii", "replace").split()
            if not words:
                stats.bad_commands += 1
                continue
            verb = words[0]
            if self.raw and verb == "send":
                self._forward(client, words)
            elif verb == "open" and len(words) == 2 and client.channel is None:
                client.channel = words[1]
                writer.write(b"< ok >")
                await writer.drain()
            elif verb == "rawmode" and client.channel is not None and not self.raw:
                writer.write(b"< ok >")
                await writer.drain()
                self.raw = True
                self._join(client)                      # on the bus from its < ok >: what it misses in
                await asyncio.sleep(HANDSHAKE_PAUSE_S)  # the pause is held
                held, client.joining = client.joining, None
                if held and not writer.transport.is_closing():
                    writer.write(b"".join(held))
                self._log(f"{client.name} on channel {client.channel} ({stats.clients} clients)")
            else:
                stats.bad_commands += 1
                if not writer.transport.is_closing():     # a client gone: no reply (asyncio would warn)
                    writer.write(b"< error unknown command >")


__all__ = ["HANDSHAKE_PAUSE_S", "MAX_COMMAND_BYTES", "HubClient", "HubSession"]
