"""Authenticated command frames, AUTOSAR SecOC style: the authenticator (sender) and the verifier
(receiver) of a truncated MAC with a freshness value. Off unless a scenario sets ``[bus] secoc``.

Why: CAN has no sender authentication. Any node that can send on the bus can build a frame with a
valid CRC-8 and alive counter (the E2E checks of bus/integrity.py guard against faults, not against
intent), so without this a spoofed RW_PWM at full duty spins a wheel, a spoofed RW_CMD commands one
and a spoofed MTQ_CMD fires the coils. With it on, those frames need the key.

Which frames: the ones that make an actuator act, i.e. what a spoofer would send:
    RW_CMD_<axis>  OBC -> wheel controller (mode and setpoint)
    MTQ_CMD        OBC -> torquer driver (coil on-times)
    RW_PWM_<axis>  wheel controller -> motor driver (duty and direction): on hardware the controller
                   and the motor driver usually share a board, but here (and on any unit built that
                   way) the duty crosses the shared bus, and a full-duty RW_PWM is the very frame the
                   attack of issue 13 used. Sensor data, telemetry and heartbeats are not commands
                   (a forged sensor frame is a different threat, left for later); SYNC and TICK_DONE
                   are simulation control.

Layout (a design choice): each secured frame has a twin in bus/adcs.dbc, ``<name>_AUTH`` at the id
+ ``SECOC_ID_OFFSET`` (0x40: the same function code, so it keeps its place in arbitration, just
behind every plain frame of that code), sent *instead of* the plain frame only when SecOC is on.
So with it off every frame on the bus is what it was, byte for byte. The twin carries the plain
frame's payload signals, then ``FRESHNESS`` (the low 8 bits of the sender's freshness counter; it
replaces the alive counter) and ``MAC`` (24 bits; it replaces the CRC-8, which it outdoes: any
corruption passes with probability 2**-24 instead of 2**-8). This is the SecOC secured PDU:
authentic PDU | truncated freshness | truncated authenticator. RW_PWM 3 -> 6 bytes, RW_CMD 4 -> 7,
MTQ_CMD 5 -> 7. A receiver with SecOC on hands its nodes the twin's fields in the plain frame's
order (the counter's place holds the truncated freshness), so no node changes; a plain frame of a
secured id is refused as ``unauthenticated``.

MAC: HMAC-SHA256 (RFC 2104, FIPS 198-1; Python's hmac and hashlib) over
    data id (the plain frame's 11-bit CAN id, 2 bytes big endian) | authentic PDU | full freshness
    (64 bits, big endian), truncated to its first 24 bits (the leftmost bits, as SecOC truncates).
AUTOSAR SecOC profile 1 ("24Bit-CMAC-8Bit-FV") uses AES-128-CMAC truncated to 24 bits with 8 freshness
bits; HMAC-SHA256 gives the same 24-bit tag from the standard library, so no new dependency (a
forger's chance per frame is 2**-24 either way; the tag length, not the primitive, sets it).
The data id is the plain frame's id, so the MAC binds the command to what it commands.

Freshness: a counter per frame id, kept in full by both ends (from 0 at the start of a run; on
hardware in non-volatile memory, so a reset never reuses a value), incremented for every frame
sent; the low 8 bits are sent. The receiver rebuilds the full value the AUTOSAR way: the smallest
value greater than the last accepted one whose low 8 bits are the received ones. A frame is refused
as ``stale_freshness`` when that value is more than ``window`` ahead (a replay of the newest frame is
always 256 ahead), as ``bad_mac`` when the MAC over the rebuilt value does not match (a forgery, or
an older frame replayed: its MAC was made over a smaller value). A jump within the window (lost
frames) is accepted and the receiver takes the new value. Only an accepted frame moves the state,
so forged and replayed frames cost the genuine stream nothing. Beyond the window (more than
``window`` frames of one id lost in a row) the receiver stays out of step; SecOC's freshness value
manager re-synchronises it with a sync message on hardware: not built here.

Key: one 16..64-byte key per run (``[bus] secoc_key`` as hex, or ``secoc_key_file`` holding the
hex, owner-only), the same for every sender and receiver. On hardware each ECU is provisioned with
its own keys in secure storage (one per sender-receiver pair or key group), never in a file.
"""
from __future__ import annotations

import hashlib
import hmac
import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import can

from bus.catalogue import MAC_BYTES, Catalogue, FrameSpec
from bus.frame import Frame
from bus.keyfile import read_private
from bus.transmitter import Transmitter

SECOC_ID_OFFSET = 0x40            # <name>_AUTH id = <name> id + 0x40 (bus/adcs.dbc)
AUTH_SUFFIX = "_AUTH"
FRESHNESS_BITS = 8                # truncated freshness sent (SecOC profile 1)
FRESHNESS_MODULO = 1 << FRESHNESS_BITS
MAX_WINDOW = FRESHNESS_MODULO - 1  # the largest jump 8 bits can tell
DEFAULT_WINDOW = MAX_WINDOW        # frames of one id that may be lost in a row and still be accepted
KEY_MIN_BYTES, KEY_MAX_BYTES = 16, 64   # AES-128's 16 (SecOC profile 1) .. SHA-256's block size
KEY_EXPECTED = f"{2 * KEY_MIN_BYTES} to {2 * KEY_MAX_BYTES} hexadecimal digits (a {KEY_MIN_BYTES}..{KEY_MAX_BYTES}-byte key)"


def tag(key: bytes, data_id: int, pdu: bytes, freshness: int) -> bytes:
    """The 24-bit truncated MAC: HMAC-SHA256(key, data_id (2 B BE) | pdu | freshness (8 B BE))[:3]."""
    msg = data_id.to_bytes(2, "big") + pdu + freshness.to_bytes(8, "big")
    return hmac.new(key, msg, hashlib.sha256).digest()[:MAC_BYTES]


def parse_key_hex(text: str, where: str) -> bytes:
    """The key written as hex (whitespace around it ignored); ValueError naming ``where`` otherwise."""
    digits = text.strip()
    if not (2 * KEY_MIN_BYTES <= len(digits) <= 2 * KEY_MAX_BYTES and len(digits) % 2 == 0
            and all(c in string.hexdigits for c in digits)):
        shown = f"{len(digits)} characters" if digits else "empty"
        raise ValueError(f"{where}: not a key ({shown}); expected {KEY_EXPECTED}")
    return bytes.fromhex(digits)


def load_key_file(path: Path, where: str) -> bytes:
    """The hex key in ``path``: a regular, owner-only file (bus/keyfile.py, the MAVLink keys' reader too)."""
    def parse(data: bytes) -> bytes:
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise ValueError(f"{where}: {path} is not hex text; expected a file of {KEY_EXPECTED}") from None
        return parse_key_hex(text, f"{where}: {path}")
    return read_private(path, f"{where}:", f"a file of {KEY_EXPECTED}", parse)


@dataclass(frozen=True)
class SecOcConfig:
    """What a run's SecOC needs: the key and the receivers' acceptance window (frames)."""
    key: bytes = field(repr=False)
    window: int = DEFAULT_WINDOW

    def __post_init__(self) -> None:
        if not KEY_MIN_BYTES <= len(self.key) <= KEY_MAX_BYTES:
            raise ValueError(f"SecOC key: {len(self.key)} bytes, expected {KEY_MIN_BYTES} .. {KEY_MAX_BYTES}")
        if isinstance(self.window, bool) or not isinstance(self.window, int) or not 1 <= self.window <= MAX_WINDOW:
            raise ValueError(f"SecOC window: {self.window!r}, expected an integer 1 .. {MAX_WINDOW}")


def secured_spec(catalogue: Catalogue, spec: FrameSpec) -> FrameSpec | None:
    """The authenticated twin of ``spec`` (``<name>_AUTH``), None when ``spec`` is not secured.
    ValueError when the DBC's twin does not carry the plain frame's payload at the expected id."""
    twin = catalogue.by_name.get(spec.name + AUTH_SUFFIX)
    if twin is None:
        return None
    where = f"{catalogue.db_path.name}: {twin.name}"
    if not twin.has_mac or twin.frame_id != spec.frame_id + SECOC_ID_OFFSET:
        raise ValueError(f"{where}: expected an authenticated frame (FRESHNESS, MAC) at id "
                         f"0x{spec.frame_id + SECOC_ID_OFFSET:03X} ({spec.name} + 0x{SECOC_ID_OFFSET:02X})")
    plain = [s for i, s in enumerate(spec.signals) if i != spec.counter_index]
    auth = [s for i, s in enumerate(twin.signals) if i != twin.counter_index]
    if [(s.name, s.length, s.signed, s.raw_min, s.raw_max) for s in plain] != \
            [(s.name, s.length, s.signed, s.raw_min, s.raw_max) for s in auth]:
        raise ValueError(f"{where}: its payload signals must be {spec.name}'s "
                         f"({', '.join(spec.payload_names)}), found {', '.join(twin.payload_names)}")
    return twin


class Authenticator:
    """Sends one secured frame id: ``frame(*payload)`` (raw payload in DBC order, as
    ``Transmitter.frame``) builds the ``_AUTH`` twin with the next freshness value and its MAC."""

    __slots__ = ("spec", "data_id", "key", "freshness", "_pack")

    def __init__(self, twin: FrameSpec, data_id: int, config: SecOcConfig) -> None:
        self.spec = twin
        self.data_id = data_id                # the plain frame's id
        self.key = config.key
        self.freshness = 0                    # full value of the last frame sent
        self._pack = twin.pack_c              # -> authentic PDU | truncated freshness

    def frame(self, *payload: int) -> Frame:
        self.freshness += 1
        p = self._pack(self.freshness & (FRESHNESS_MODULO - 1), *payload)
        return Frame(self.spec.frame_id, p + tag(self.key, self.data_id, p[:-1], self.freshness))


def sender(catalogue: Catalogue, name: str, config: SecOcConfig | None):
    """What a node sends frame ``name`` with: a Transmitter (SecOC off, or a frame it does not
    secure), else the Authenticator of its ``_AUTH`` twin. Both have ``frame(*payload)``."""
    spec = catalogue[name]
    twin = secured_spec(catalogue, spec) if config is not None else None
    return Transmitter(spec) if twin is None else Authenticator(twin, spec.frame_id, config)


class Verifier:
    """One listener's freshness state for the secured frames (last accepted full value per id)."""

    def __init__(self, config: SecOcConfig) -> None:
        self.key = config.key
        self.window = config.window
        self.last: dict[int, int] = {}

    def verify(self, twin_id: int, data_id: int, data: bytes) -> str | None:
        """None (and the freshness moved on) when the frame is fresh and its MAC right, else the
        reason: ``stale_freshness`` or ``bad_mac``. ``data`` has the twin's length (checked before)."""
        last = self.last.get(twin_id, 0)
        received = data[-MAC_BYTES - 1]
        fresh = (last & ~(FRESHNESS_MODULO - 1)) | received
        if fresh <= last:
            fresh += FRESHNESS_MODULO
        if fresh - last > self.window:
            return "stale_freshness"
        if not hmac.compare_digest(tag(self.key, data_id, data[:-MAC_BYTES - 1], fresh), data[-MAC_BYTES:]):
            return "bad_mac"
        self.last[twin_id] = fresh
        return None


def make_check(twin: FrameSpec, plain: FrameSpec, verifier: Verifier, layout_check: Callable,
               rejects) -> Callable[[can.Message], tuple | None]:
    """The reception check of ``twin`` for a listener with SecOC on: classic frame and length, then
    freshness and MAC (``verifier``), then the catalogue's layout and range checks
    (``layout_check``); fields in ``plain``'s order (its counter's place: the truncated freshness)."""
    length, twin_id, data_id = twin.length, twin.frame_id, plain.frame_id
    names = twin.field_names
    order = tuple(twin.counter_index if i == plain.counter_index else names.index(s.name)
                  for i, s in enumerate(plain.signals))
    verify = verifier.verify

    def check(msg: can.Message) -> tuple | None:
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd:
            rejects["not_classic"] += 1
            return None
        data = bytes(msg.data)
        if len(data) != length or msg.dlc != length:
            rejects["wrong_length"] += 1
            return None
        reason = verify(twin_id, data_id, data)
        if reason is not None:
            rejects[reason] += 1
            return None
        fields = layout_check(msg)
        return None if fields is None else tuple(fields[i] for i in order)
    return check


def refuse_unauthenticated(rejects) -> Callable[[can.Message], None]:
    """The check of a secured frame's plain id when SecOC is on: refused, counted ``unauthenticated``."""
    def check(msg: can.Message) -> None:
        rejects["unauthenticated"] += 1
        return None
    return check
