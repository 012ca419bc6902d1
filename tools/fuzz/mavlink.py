"""Fuzz target ``mavlink``: datagrams at the flight's signed MAVLink link (flightsw/tmtc/link.py),
random or made of valid packets (unsigned, or signed with another key) cut, flipped or glued; the
link must neither raise nor obey them (tools/commands/fuzz_cmd.py, `adcs fuzz --help`).
"""
from __future__ import annotations

import random

from tools.fuzz.harness import Crash, Harness


# signing timestamp of the fuzzer's own signed packets (10 us units since 2015: 2026-01-01 00:00 UTC):
# a fixed one, not the wall clock, so a budget and seed give the same datagrams in every run
FIXED_SIGNING_TIMESTAMP = 34_715_520_000_000


def mavlink(h: Harness, rng: random.Random, n: int) -> None:
    from flightsw.tmtc.commands import COMMAND_IDS
    from flightsw.tmtc.link import MavlinkLink
    from flightsw.tmtc.signing import make_parser
    from tools import scenario
    from tools.composition.flight_system import build_flight
    _nodes, app = build_flight(h.cat, scenario.load("mission", {"scenario": {"duration_s": 10.0}}))
    key = bytes(range(32))
    link = MavlinkLink(app, "udpin:127.0.0.1:0", key)
    try:
        mod = link.mod
        packets = []
        for sender_key in (None, bytes(range(1, 33))):          # unsigned, and signed with another key
            out = _Packets()
            mav = make_parser(mod, out, 255, 190, sender_key, sign_outgoing=sender_key is not None)
            mav.signing.timestamp = FIXED_SIGNING_TIMESTAMP      # the same inputs for the same seed
            for msg in (mod.MAVLink_command_long_message(1, 1, COMMAND_IDS["SET_MODE"], 0, 1, 0, 0, 0, 0, 0, 0),
                        mod.MAVLink_param_set_message(1, 1, b"CTRL_WN", 0.9, mod.MAV_PARAM_TYPE_REAL32),
                        mod.MAVLink_param_request_list_message(1, 1),
                        mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
                        mod.MAVLink_statustext_message(6, b"hello", 0, 0)):
                mav.send(msg)
            packets += out.packets
        mode, params = app.modes.mode, dict(app.params)
        addr = ("127.0.0.1", 40000)
        for _ in range(n):
            data = _datagram(rng, packets)

            def receive(data=data):
                link.receive(data, addr)
                if link.malformed["parser_error"]:
                    raise Crash("the MAVLink parser raised inside the link (parser_error)")
                if app.modes.mode != mode or dict(app.params) != params:
                    raise Crash("the link obeyed a datagram that is unsigned, corrupt or signed with another key")
            h.guarded("mavlink", data, receive)
            link.malformed["parser_error"] = 0
    finally:
        link.close()


class _Packets:
    """A MAVLink parser's file: keeps the packets it writes."""

    def __init__(self) -> None:
        self.packets: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.packets.append(bytes(buf))


def _datagram(rng: random.Random, packets: list[bytes]) -> bytes:
    """Random bytes, or valid packets (unsigned, or with another key's signature) cut, flipped or glued."""
    r = rng.random()
    if r < 0.2:
        return rng.randbytes(rng.randint(0, 300))
    if r < 0.3:                              # an unknown message id
        payload = rng.randbytes(rng.randint(1, 40))
        return (bytes([0xFD, len(payload), 0, 0, rng.randrange(256), 255, 190])
                + rng.randrange(40000, 0xFFFFFF).to_bytes(3, "little") + payload + rng.randbytes(2))
    data = bytearray(b"".join(rng.choice(packets) for _ in range(rng.randint(1, 3))))
    for _ in range(rng.randint(0, 3)):
        k = rng.random()
        if k < 0.4 and data:
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif k < 0.7:
            data = data[:rng.randrange(len(data) + 1)]
        else:
            i = rng.randrange(len(data) + 1)
            data[i:i] = rng.randbytes(rng.randint(1, 8))
    return bytes(data)
