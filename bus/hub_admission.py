"""The hub's connection limits: how many connections, how many from one address, how many in their handshake.

Bounds (bus/socketcand_hub.py's docstring): at most ``max_clients`` connections at a time and
``max_per_address`` from one address, a new one refused with the reason it is told; at most
``MAX_PENDING_PER_ADDRESS`` of one address in their handshake, a new one evicting the oldest of them
(counted ``evicted``), so a flood of silent connections never locks out a client that speaks.  A
connection over a limit first waits up to ``FULL_GRACE_S`` for a client that just hung up to be
processed.
"""
from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from bus.hub_session import HubClient
    from bus.hub_stats import HubStats

FULL_GRACE_S, FULL_GRACE_STEPS = 0.5, 10   # at the limit: wait this long for a leaving client first
MAX_PENDING_PER_ADDRESS = 4     # connections of one address in their handshake at once


class HubAdmission:
    """The hub's connections by address, and those still in their handshake."""

    def __init__(self, max_clients: int, max_per_address: int, stats: HubStats, log: Callable[[str], None]) -> None:
        self.max_clients, self.max_per_address = max_clients, max_per_address
        self._stats, self._log = stats, log
        self.writers: set[asyncio.StreamWriter] = set()      # every connection holding a slot
        self._by_address: dict[str, list[HubClient]] = {}     # address -> its connections, oldest first
        self._pending: dict[str, list[HubClient]] = {}        # address -> its connections in handshake

    async def refusal(self, address: str) -> tuple[str, bytes] | None:
        """A new connection from ``address``: the oldest in its handshake evicted if need be, then,
        after the grace, why it is refused and what it is told (None: it is not)."""
        self._evict_oldest_pending(address)
        for _ in range(FULL_GRACE_STEPS):     # a client that just hung up (a connection probe) may not be
            if not self._full(address):                    # processed yet: give it a moment to leave
                break
            await asyncio.sleep(FULL_GRACE_S / FULL_GRACE_STEPS)
        return self._full(address)

    def admit(self, client: HubClient) -> None:
        """``client`` holds a slot, in its handshake."""
        self.writers.add(client.writer)
        self._by_address.setdefault(client.address, []).append(client)
        self._pending.setdefault(client.address, []).append(client)

    def handshake_done(self, client: HubClient) -> None:
        """``client`` is in raw mode."""
        self._pending[client.address].remove(client)

    def release(self, client: HubClient) -> None:
        """``client`` is gone: its slot is free."""
        self.writers.discard(client.writer)
        for table in (self._by_address, self._pending):
            others = table.get(client.address, [])
            if client in others:
                others.remove(client)
            if not others:
                table.pop(client.address, None)

    def _full(self, address: str) -> tuple[str, bytes] | None:
        """Why a new connection from ``address`` is refused and what it is told (None: it is not)."""
        if len(self.writers) >= self.max_clients:
            return f"{self.max_clients} clients already connected (--max-clients)", b"< error too many clients >"
        if len(self._by_address.get(address, ())) >= self.max_per_address:
            return (f"{self.max_per_address} clients from {address} already connected",
                    f"< error too many clients from {address} >".encode("ascii", "replace"))
        return None

    def _evict_oldest_pending(self, address: str) -> None:
        """If ``address`` has MAX_PENDING_PER_ADDRESS connections in their handshake already, the oldest
        of them is closed (a flood of silent ones never holds more)."""
        pending = self._pending.get(address, [])
        if len(pending) >= MAX_PENDING_PER_ADDRESS:
            oldest = pending.pop(0)
            self._by_address[address].remove(oldest)          # its slot is free now, not when it is gone
            self.writers.discard(oldest.writer)
            self._stats.evicted += 1
            self._log(f"{oldest.name} dropped: {MAX_PENDING_PER_ADDRESS} connections from {address} in their "
                      "handshake, a new one came")
            if oldest.task is not None:
                oldest.task.cancel()


__all__ = ["FULL_GRACE_S", "FULL_GRACE_STEPS", "MAX_PENDING_PER_ADDRESS", "HubAdmission"]
