"""Heartbeat monitor: the last tick each node's HB_<node> frame arrived (CANopen node guarding)."""
from __future__ import annotations

from bus.catalogue import Catalogue


class HeartbeatMonitor:
    def __init__(self, catalogue: Catalogue, nodes: tuple[str, ...]) -> None:
        self.name = "OBC heartbeat monitor"
        self.nodes = nodes
        self._state = {n: catalogue[f"HB_{n}"].getter("STATE") for n in nodes}   # KeyError: a node the DBC lacks
        self.last_tick: dict[str, int] = {n: -1 for n in nodes}
        self.state: dict[str, int] = {n: 0 for n in nodes}
        self.tick = 0

    def subscriptions(self):
        return {f"HB_{n}": self._handler(n) for n in self.nodes}

    def _handler(self, node: str):
        state = self._state[node]

        def handle(fields: tuple) -> None:
            self.last_tick[node] = self.tick
            self.state[node] = state(fields)
        return handle

    def silent(self, node: str, timeout_ticks: int) -> bool:
        """No heartbeat for ``timeout_ticks`` (counting from boot for a node never heard)."""
        return self.tick - self.last_tick[node] > timeout_ticks

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
