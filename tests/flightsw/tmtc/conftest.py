"""A flight link on 127.0.0.1 in front of a (not running) ADCS application, and a synchronous ground
client for it: the tests call ``link.service(tick)`` themselves, so nothing depends on threads."""
from __future__ import annotations

import select
import socket

import flightsw.tmtc  # noqa: F401
from bus.catalogue import default_catalogue
from flightsw.tmtc import dialect
from flightsw.tmtc.link import MavlinkLink
from flightsw.tmtc.signing import make_parser, reset_parser
from tools import scenario
from tools.composition.flight_system import build_flight

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))


class Writer:
    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.packets.append(bytes(buf))


class Client:
    """Builds packets (signed with ``key``, or not) and exchanges them with the link."""

    def __init__(self, link: MavlinkLink, key: bytes | None = KEY, system_id: int = 255) -> None:
        self.link = link
        self.mod = dialect.load()
        self.out = Writer()
        self.mav = make_parser(self.mod, self.out, system_id, 190, key, sign_outgoing=key is not None)
        self.rx = make_parser(self.mod, None, 0, 0, None, False)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.tick = 0

    def packet(self, msg) -> bytes:
        self.mav.send(msg)
        return self.out.packets.pop()

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, ("127.0.0.1", self.link.port))

    def exchange(self, *packets: bytes, ticks: int = 3) -> list:
        for p in packets:
            self.send_raw(p)
        out = []
        for _ in range(ticks):
            self.link.service(self.tick)
            self.tick += 1
            out += self.drain(0.0)
        return out + self.drain(0.02)

    def drain(self, wait_s: float) -> list:
        out = []
        while select.select([self.sock], [], [], wait_s)[0]:
            data = self.sock.recv(65536)
            m = self.rx.parse_char(data)
            while m is not None:
                out.append(m)
                m = self.rx.parse_char(b"")
            reset_parser(self.rx)
        return out

    def close(self) -> None:
        self.sock.close()


def make_link(**adcs):
    scn = scenario.load("mission", {"adcs": adcs} if adcs else None)
    scn.windows.clear()
    _nodes, app = build_flight(default_catalogue(), scn)
    return app, MavlinkLink(app, "udpin:127.0.0.1:0", KEY)


def of_type(msgs, name: str) -> list:
    return [m for m in msgs if m.get_type() == name]


import pytest  # noqa: E402


class Env:
    """What a link test needs: the app, the link, clients, helpers."""
    KEY, OTHER_KEY = KEY, OTHER_KEY
    of_type = staticmethod(of_type)

    def __init__(self) -> None:
        self.app, self.link = make_link()
        self.clients: list[Client] = []

    def client(self, key: bytes | None = KEY, system_id: int = 255) -> Client:
        c = Client(self.link, key, system_id)
        self.clients.append(c)
        return c

    def close(self) -> None:
        for c in self.clients:
            c.close()
        self.link.close()


@pytest.fixture
def env():
    e = Env()
    yield e
    e.close()
