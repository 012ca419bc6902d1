"""A node host: the part of a process that sits on one bus and runs the nodes it carries.

A node (a device emulator, a firmware, a driver) only talks through frames:

    subscriptions() -> {frame name: handler(fields)}   raw fields of each accepted frame
    on_sync(tick, send)                                 runs its work for SYNC ``tick``

Frames are handled as they arrive; the work of tick k runs when SYNC(k) arrives, on the data
received before it; what a node sends in tick k is consumed by the others at SYNC(k+1), also
by nodes of the same host (a bus does not echo a sender's frames, so the host hands them over
itself, after its nodes ran: the same timing as across the bus). After
every node ran, the host sends its TICK_DONE(k) frame, which the lockstep time master waits for
(in real time the master only measures it). So the same nodes run unchanged in lockstep or real
time, in one process or many.

A node may also take frames raw, before any check (``raw_subscriptions() -> {frame name:
tap(msg)}``, SYNC included, before the tick it starts runs): a board that runs its own checks.

With SecOC on (``secoc_config``, bus/secoc.py), a node that subscribes to a secured command frame
(RW_CMD, RW_PWM, MTQ_CMD) gets the fields of its authenticated twin once freshness and MAC are
verified, in the plain frame's order; the plain frame itself is refused (``unauthenticated``). The
host also takes the streams' sync frames, runs a SYNC only after its SYNC_MAC and sends its
TICK_DONE authenticated. A node with ``attach_receiver(receiver)`` is given the host's receiver
(its reject counts and SecOC state: the OBC's link monitor, flightsw/drivers/link_monitor.py).
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Callable, Iterable, Protocol

import can

from bus import secoc
from bus.catalogue import Catalogue
from bus.nodes import SYNC_ID
from bus.receiver import Receiver

Send = Callable[[can.Message], None]


class Node(Protocol):
    name: str

    def subscriptions(self) -> dict[str, Callable[[tuple], None]]: ...

    def on_sync(self, tick: int, send: Send) -> None: ...


def _tapped(check: Callable[[can.Message], tuple | None], taps: tuple[Callable[[can.Message], None], ...]):
    """``check`` of a frame that ``taps`` (raw subscribers) get first, as received."""
    def tap_then_check(msg: can.Message) -> tuple | None:
        for tap in taps:
            tap(msg)
        return check(msg)
    return tap_then_check


class NodeHost:
    """Dispatches received frames to its nodes and runs them on SYNC."""

    def __init__(self, bus: can.BusABC, catalogue: Catalogue, nodes: Iterable[Node],
                 tick_done: str | None = None, name: str = "host",
                 secoc_config: secoc.SecOcConfig | None = None) -> None:
        self.bus = bus
        self.name = name
        self.nodes = list(nodes)
        self.catalogue = catalogue
        self.rejects: Counter = Counter()
        self.receiver = Receiver(catalogue, self.rejects, secoc_config)
        self._sync_tick = catalogue.by_id[SYNC_ID].getter("TICK")
        handlers: dict[int, list[Callable[[tuple], None]]] = {SYNC_ID: [self._on_sync_frame]}
        for node in self.nodes:
            for frame_name, handler in node.subscriptions().items():
                if frame_name.endswith(secoc.AUTH_SUFFIX):
                    raise ValueError(f"{getattr(node, 'name', node)}: subscribes to {frame_name}; subscribe to "
                                     f"the plain frame (the host verifies its authenticated twin when SecOC is on)")
                spec = catalogue[frame_name]
                handlers.setdefault(spec.frame_id, []).append(handler)
                twin = secoc.secured_spec(catalogue, spec) if secoc_config is not None else None
                if twin is not None:
                    handlers.setdefault(twin.frame_id, []).append(handler)
        if secoc_config is not None:
            for frame_id in secoc.listened_ids(catalogue):           # checked, handed to no node
                handlers.setdefault(frame_id, [])
        for node in self.nodes:
            attach = getattr(node, "attach_receiver", None)
            if attach is not None:
                attach(self.receiver)
        # frame id -> (check, handlers): what this host validates and hands to its nodes
        self._routes = {i: (self.receiver.checker(catalogue.by_id[i]), tuple(h)) for i, h in handlers.items()}
        raw: dict[int, list[Callable[[can.Message], None]]] = {}
        for node in self.nodes:     # a board behind a CAN adapter (bus/slcan_board.py) takes frames raw
            for frame_name, tap in getattr(node, "raw_subscriptions", dict)().items():
                raw.setdefault(catalogue[frame_name].frame_id, []).append(tap)
        for i, taps in raw.items():
            check, subscribed = self._routes.get(i, (lambda msg: None, ()))
            self._routes[i] = (_tapped(check, tuple(taps)), subscribed)
        self._known = frozenset(catalogue.by_id)
        self._tick_done = secoc.time_sender(catalogue, tick_done, secoc_config) if tick_done else None
        self._verifier = self.receiver.verifier
        self._local: list[can.Message] = []
        self.keep_local = True
        if getattr(bus, "arbiter", None) is not None:     # the bus model delivers our own frames too
            bus.set_echo(self._deliver_now, frozenset(self._routes))
            self.keep_local = False
        self.tick = -1
        self.frames_in = 0
        self.busy_s = 0.0          # wall time spent running nodes, when measure_busy (benchmarks)
        self.measure_busy = False

    def send(self, msg: can.Message) -> None:
        """Put a node's frame on the bus; keep it for local subscribers too (unless the bus echoes
        what it sends to ``deliver_locally``: a fault injector, bus/fault_injector.py)."""
        self.bus.send(msg)
        if self.keep_local and msg.arbitration_id in self._routes:
            self._local.append(msg)

    def deliver_locally(self, msg: can.Message) -> None:
        """Hand a frame this host sent to its own subscribers, at the end of the tick."""
        if msg.arbitration_id in self._routes:
            self._local.append(msg)

    def _deliver_now(self, msg: can.Message) -> None:
        """One of this host's frames, delivered by the bus model (bus/lockstep_bus.py ``set_echo``)."""
        self.frames_in += 1
        self.handle_all((msg,))

    def handle(self, msg: can.Message) -> None:
        """Validate one frame and hand its fields to the nodes that subscribed to it."""
        self.handle_all((msg,))

    def handle_all(self, frames: Iterable[can.Message]) -> None:
        """``handle`` for each frame in turn (the 5 ms path: one loop, no call per frame)."""
        routes = self._routes
        for msg in frames:
            route = routes.get(msg.arbitration_id)
            if route is None:
                if msg.arbitration_id not in self._known or msg.is_extended_id:
                    self.receiver.accept(msg)      # counts unknown / non-classic; not ours otherwise
                continue
            fields = route[0](msg)
            if fields is not None:
                for handler in route[1]:
                    handler(fields)

    def _on_sync_frame(self, fields: tuple) -> None:
        self.run_tick(self._sync_tick(fields))

    def run_tick(self, tick: int) -> None:
        start = time.perf_counter() if self.measure_busy else 0.0
        self.tick = tick
        if self._verifier is not None:
            self._verifier.tick = tick
        send = self.send
        for node in self.nodes:
            node.on_sync(tick, send)
        if self._local:
            local, self._local = self._local, []
            self.frames_in += len(local)
            self.handle_all(local)
        if self._tick_done is not None:
            self.bus.send(self._tick_done.frame_with_counter(tick))
        if self.measure_busy:
            self.busy_s += time.perf_counter() - start

    def poll(self) -> int:
        """Handle every frame already waiting; returns how many (never blocks)."""
        drain = getattr(self.bus, "drain", None)
        if drain is not None and self.bus._filters is None:       # the lockstep bus: all at once
            frames = drain()
            self.handle_all(frames)
            self.frames_in += len(frames)
            return len(frames)
        n = 0
        recv = self.bus.recv
        while (msg := recv(0)) is not None:
            self.handle(msg)
            n += 1
        self.frames_in += n
        return n

    def serve(self, until_tick: int, idle_timeout_s: float = 5.0) -> None:
        """Blocking loop for a host in its own process: runs until SYNC ``until_tick`` is done.

        Raises TimeoutError when the bus is silent for ``idle_timeout_s`` (a silent time master).
        """
        while self.tick < until_tick:
            msg = self.bus.recv(idle_timeout_s)
            if msg is None:
                raise TimeoutError(f"{self.name}: no frame for {idle_timeout_s} s while waiting for "
                                   f"tick {self.tick + 1} (is the time master running?)")
            self.frames_in += 1
            self.handle(msg)
