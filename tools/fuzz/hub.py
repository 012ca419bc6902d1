"""Fuzz targets on the socketcand hub (bus/socketcand_hub.py): ``hub_parser`` (its ``send`` parser
against an independent reference made of regular expressions) and ``hub_stream`` (a live hub on
127.0.0.1 fed random byte streams, then a marker frame that must still come through within 30 s).
What each feeds and checks: the target list of tools/commands/fuzz_cmd.py (`adcs fuzz --help`).
"""
from __future__ import annotations

import random
import re
import socket
import time

import can

from tools.fuzz.harness import Crash, Harness
from tools.fuzz.mutate import NOISE

HEXCHARS = "0123456789abcdefABCDEF"
REF_ID = re.compile(r"[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8}")
REF_BYTE = re.compile(r"[0-9A-Fa-f]{1,2}")


def _reference_send(words: list[str]) -> bool:
    """Independent statement of a valid ``send`` (see bus/socketcand_hub.py)."""
    if len(words) < 3 or not REF_ID.fullmatch(words[1]):
        return False
    if int(words[1], 16) > (0x7FF if len(words[1]) == 3 else 0x1FFFFFFF):
        return False
    data = words[3:]
    return (re.fullmatch(r"[0-8]", words[2]) is not None and int(words[2]) == len(data)
            and all(REF_BYTE.fullmatch(b) for b in data))


def _hub_words(rng: random.Random) -> list[str]:
    def token(valid: str, max_len: int) -> str:
        if rng.random() < 0.6:
            return valid
        return "".join(rng.choice(NOISE if rng.random() < 0.3 else HEXCHARS) for _ in range(rng.randint(0, max_len)))
    ident = f"{rng.randrange(0x800):03X}" if rng.random() < 0.7 else f"{rng.randrange(1 << 32):08x}"
    n = rng.randint(0, 9)
    data = [token(f"{rng.randrange(256):x}", 3) for _ in range(n)]
    words = ["send", token(ident, 10), token(f"{n:X}" if rng.random() < 0.9 else str(rng.randint(0, 20)), 2), *data]
    return [w for w in " ".join(words).split()]      # as the hub splits a command


def hub_parser(h: Harness, rng: random.Random, n: int) -> None:
    from bus.socketcand_hub import _parse_send
    for _ in range(n):
        words = _hub_words(rng)
        out: list = []
        h.guarded("hub_parser", words, lambda words=words, out=out: out.append(_parse_send(words)))
        if out and (out[0] is not None) != _reference_send(words):
            h.crash("hub_parser", Crash(f"parser says {out[0]!r}, the reference disagrees"), words)
        elif out and out[0] is not None and bytes.fromhex(out[0][1].decode()) != bytes(int(b, 16) for b in words[3:]):
            h.crash("hub_parser", Crash("data changed on the way"), words)


def hub_stream(h: Harness, rng: random.Random, n: int) -> None:
    """Random byte streams at a live hub; a python-can listener checks what it forwards."""
    import logging
    from bus.socketcand_hub import LOOPBACK, SocketcandHub
    from bus.transport import open_bus
    logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.CRITICAL)
    with SocketcandHub() as hub:
        listener = open_bus("socketcand", "can0", host=LOOPBACK, port=hub.port)
        try:
            _stream_sessions(h, rng, n, hub.port)
            _check_hub_serves(h, hub, listener, n)
        finally:
            listener.shutdown()


def _stream_sessions(h: Harness, rng: random.Random, n: int, port: int) -> None:
    done = 0
    while done < n:
        s = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        try:
            s.recv(64)
            s.sendall(b"< open can0 >< rawmode >" if rng.random() < 0.9 else rng.randbytes(20))
            for _ in range(min(n - done, rng.randint(1, 200))):
                done += 1
                r = rng.random()
                if r < 0.5:
                    chunk = ("< " + " ".join(_hub_words(rng)) + " >").encode("latin-1", "replace")
                elif r < 0.8:
                    chunk = "".join(rng.choice(NOISE) for _ in range(rng.randint(1, 40))).encode("latin-1")
                elif r < 0.98:
                    chunk = rng.randbytes(rng.randint(1, 300))
                else:
                    chunk = b"<" + b"x" * rng.randint(200, 3000)          # over-long commands
                h.ran["hub_stream"] += 1
                try:
                    s.sendall(chunk)
                except OSError:
                    break                                  # the hub hung up on garbage: allowed
        finally:
            s.close()


def _check_hub_serves(h: Harness, hub, listener, n: int) -> None:
    from bus.socketcand_hub import LOOPBACK
    from bus.transport import open_bus
    marker = can.Message(arbitration_id=0x7FE, data=b"fuzzdone", is_extended_id=False)
    sender = open_bus("socketcand", "can0", host=LOOPBACK, port=hub.port)
    try:
        sender.send(marker)
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            msg = listener.recv(1.0)
            if msg is None:
                continue
            limit = 0x1FFFFFFF if msg.is_extended_id else 0x7FF
            if not 0 <= msg.arbitration_id <= limit or msg.dlc > 8:
                h.crash("hub_stream", Crash(f"forwarded an invalid frame {msg}"), msg)
            if msg.arbitration_id == 0x7FE and bytes(msg.data) == b"fuzzdone":
                return
        h.crash("hub_stream", Crash("the hub stopped forwarding after the garbage"), n)
    finally:
        sender.shutdown()
