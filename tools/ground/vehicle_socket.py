"""The ground link's UDP socket to the flight side (tools/ground/station.py's ``GroundLink``).

``udpout:HOST:PORT``: bound to an ephemeral loopback port and connected to the listening flight
side. ``udpin:HOST:PORT``: bound to the port the flight side sends to; the vehicle's address is not
known until the link ``learn``s it from a trusted packet, and nothing is sent before. An endpoint
that cannot be bound or connected is a ValueError naming it.
"""
from __future__ import annotations

import socket

from flightsw.tmtc import endpoint as ep

RECEIVE_BUFFER_BYTES = 4 << 20     # SO_RCVBUF: a burst of telemetry waits here while a tool is busy
DATAGRAM_MAX_BYTES = 65536


class VehicleSocket:
    """The UDP socket and the vehicle's address; pymavlink's file (``write``) for the ground's parser."""

    def __init__(self, end: ep.Endpoint) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        try:
            if end.kind == "udpin":
                self.sock.bind(end.address)
            else:
                self.sock.bind((ep.LOOPBACK, 0))
                self.sock.connect(end.address)
        except OSError as exc:
            self.sock.close()
            raise ValueError(f"--link {end}: cannot {'listen' if end.kind == 'udpin' else 'connect'} "
                             f"({exc.strerror}); expected a free loopback port") from None
        self.connected = end.kind == "udpout"
        self.peer: tuple | None = None          # udpin: where the vehicle's trusted packets come from

    @property
    def known(self) -> bool:
        """Whether there is somewhere to send to (connected, or the vehicle's address learnt)."""
        return self.connected or self.peer is not None

    def learn(self, addr: tuple) -> bool:
        """udpin: send from now on to ``addr``, the source of a trusted packet; True the first time."""
        if self.connected or self.peer == addr:
            return False
        first = self.peer is None
        self.peer = addr
        return first

    def write(self, buf: bytes) -> None:
        try:
            if self.connected:
                self.sock.send(buf)
            elif self.peer is not None:
                self.sock.sendto(buf, self.peer)
        except OSError:
            pass

    def recv(self, timeout: float) -> tuple[bytes, tuple]:
        """One datagram and its source within ``timeout`` s; socket.timeout, or ConnectionRefusedError
        (udpout: nobody listening yet, an ICMP port unreachable), if none came."""
        self.sock.settimeout(timeout)
        return self.sock.recvfrom(DATAGRAM_MAX_BYTES)

    def waiting(self) -> list[tuple[bytes, tuple]]:
        """Every datagram already waiting (with its source), without blocking."""
        out = []
        self.sock.setblocking(False)
        try:
            while True:
                try:
                    out.append(self.sock.recvfrom(DATAGRAM_MAX_BYTES))
                except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                    break
        finally:
            self.sock.setblocking(True)
        return out

    def close(self) -> None:
        self.sock.close()
