"""The link's UDP socket and the ground stations it sends telemetry to.

``bind_socket``: a non-blocking UDP socket on the endpoint (udpin) or an ephemeral loopback port
(udpout). ``Peers``: the UDP source addresses of the ground stations heard from, at most MAX_PEERS;
a peer that sent a validly signed packet is displaced only by another signed one.
"""
from __future__ import annotations

import errno
import socket
import time
from collections import Counter

from flightsw.tmtc import endpoint as ep

MAX_PEERS = 8
PEER_TIMEOUT_S = 5.0              # wall clock: a ground station silent this long is forgotten
                                  # (ground stations send HEARTBEAT at 1 Hz)
PEER_STALE_S = 2.5                # silent this long (2.5 missed heartbeats): first to make room


def bind_socket(end: ep.Endpoint) -> socket.socket:
    """A non-blocking UDP socket for the link: bound to the endpoint (udpin; a port in use is a
    ValueError: SO_REUSEADDR is deliberately not set) or to an ephemeral loopback port (udpout)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    addr = end.address if end.kind == "udpin" else (ep.LOOPBACK, 0)
    try:
        sock.bind(addr)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise ValueError(f"MAVLink endpoint {end}: port {end.port} is already in use (another adcs sim or "
                             "ground station?); expected a free port") from None
        raise ValueError(f"MAVLink endpoint {end}: cannot bind ({exc.strerror})") from None
    sock.setblocking(False)
    return sock


class Peers:
    """The ground stations heard from (their UDP source addresses); telemetry goes to each.

    At most MAX_PEERS. A peer that sent a validly signed packet is displaced only by another signed
    one: an unsigned newcomer replaces an unsigned peer (a stale one first, else the least recently
    heard) or, when every slot is signed, is not added (counted in ``peers_refused``); a signed
    newcomer replaces a stale peer first (a tool that has exited), else an unsigned one, else the
    least recently heard. ``fixed``: the udpout target, always sent to and never expired."""

    def __init__(self, sock: socket.socket, stats: Counter, fixed: tuple | None = None) -> None:
        self.sock, self.stats, self.fixed = sock, stats, fixed
        self.seen: dict[tuple, tuple[float, bool]] = {}      # addr -> (last heard, ever signed)

    def heard(self, addr: tuple, signed: bool = False) -> None:
        if addr == self.fixed:
            return
        old = self.seen.pop(addr, None)
        signed = signed or (old is not None and old[1])
        now = time.monotonic()
        if len(self.seen) >= MAX_PEERS:
            order = list(self.seen.items())                       # least recently heard first
            stale = [a for a, (t, sig) in order if now - t > PEER_STALE_S and (signed or not sig)]
            unsigned = [a for a, (_, sig) in order if not sig]
            victims = stale + unsigned + ([a for a, _ in order] if signed else [])
            if not victims:
                self.stats["peers_refused"] += 1
                return
            del self.seen[victims[0]]
        self.seen[addr] = (now, signed)

    def expire(self) -> None:
        now = time.monotonic()
        for addr in [a for a, (t, _) in self.seen.items() if now - t > PEER_TIMEOUT_S]:
            del self.seen[addr]

    @property
    def any(self) -> bool:
        return bool(self.seen) or self.fixed is not None

    def write(self, buf: bytes) -> None:
        for addr in ([self.fixed] if self.fixed is not None else []) + list(self.seen):
            try:
                self.sock.sendto(buf, addr)
                self.stats["tx_datagrams"] += 1
            except (BlockingIOError, InterruptedError):
                self.stats["tx_dropped"] += 1
            except OSError:
                self.stats["tx_dropped"] += 1
                self.seen.pop(addr, None)
