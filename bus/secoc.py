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
                   are authenticated their own way (below).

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
so forged and replayed frames cost the genuine stream nothing.

Re-synchronisation (AUTOSAR's freshness value manager sends an authenticated synchronisation
message for the same reason): beyond the window (more than ``window`` frames of one id lost in a
row, e.g. a jam of the bus) the rebuilt value is wrong and every genuine frame fails. So each
sender also sends, once a second per stream (``SYNC_PERIOD_MS``, right after a frame of it),
``SECOC_SYNC_<node>``: the stream (``STREAM``, the DBC's value table names it), its full freshness
(``FV_HIGH`` * 256 + ``FRESHNESS``, 37 bits) and a MAC over (the sync frame's id | STREAM and
FV_HIGH | the full value). A receiver takes a sync whose value is ahead of its own and whose MAC
matches; an old or replayed one (not ahead) changes nothing. When the sync shows the receiver was
out of step (ahead by more than the window), the frames it refused since its last accepted one were
the sender's own, not forgeries: up to the sync's jump they are moved from ``bad_mac`` /
``stale_freshness`` to ``out_of_step``, and the frames that never arrived are counted per stream
(``lost``). So a stream is back within a second of a jam's end whatever its length, and the
counters tell a loss from a forgery.

Back-off (against brute force of the 24-bit MAC): every MAC failure of a stream (its frames and its
syncs) takes a token from the stream's bucket of ``BACKOFF_BURST`` (16: more than the ~11 genuine
frames an out-of-step 10 Hz stream fails before its next sync), refilled by one every
``BACKOFF_REFILL_TICKS`` (1 s). With the bucket empty the stream's frames are refused unchecked as
``backoff``: a forger gets 16 guesses, then one a second, so one forgery takes 2**24 s (194 days)
per stream instead of 2**24 checks (57 min at 4,900 a second). The cost: while a forger keeps the
bucket empty, the genuine frames of that stream are refused too, a denial of service the same as
jamming the bus, which a keyless node can do anyway; the stream lost is an FDIR event.

Time frames (``[bus] secoc = true`` authenticates them too): the tick is its own full freshness.
The time master sends ``SYNC_MAC`` (the SecOC cryptographic PDU of the SYNC, sent as a separate
frame: AUTOSAR's secured I-PDU collection) just before each SYNC, so SYNC itself is unchanged: MAC
over (SYNC's id | its tick bytes | the tick). A host runs the tick of a SYNC only when the SYNC_MAC
received just before it carries that tick and its MAC matches, and the tick is ahead of the last one
it ran (``unauthenticated``, ``bad_mac``, ``stale_freshness`` otherwise): a restarted master,
which never reuses a tick, is followed at once, a forged or replayed SYNC never. A jump (any tick
but the next) is checked from a bucket of ``TIME_JUMP_BURST`` (refilled once a second), the next
tick always: forging the next tick gains nothing, the master sends it anyway. Each host sends
``TICK_DONE_<host>_AUTH`` (tick and MAC over the plain TICK_DONE's id, tick bytes and tick) instead
of TICK_DONE; the master takes it for the tick it announced only.

Key: one 16..64-byte key per run (``[bus] secoc_key`` as hex, or ``secoc_key_file`` holding the
hex, owner-only), the same for every sender and receiver. On hardware each ECU is provisioned with
its own keys in secure storage (one per sender-receiver pair or key group), never in a file.
"""
from __future__ import annotations

import functools
import hashlib
import hmac
import string
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import can

from bus.catalogue import MAC_BYTES, Catalogue, FrameSpec
from bus.contract import TICK_MS, TICKS_PER_S
from bus.frame import Frame
from bus.keyfile import read_private
from bus.nodes import SYNC_ID
from bus.transmitter import Transmitter

SECOC_ID_OFFSET = 0x40            # <name>_AUTH id = <name> id + 0x40 (bus/adcs.dbc)
AUTH_SUFFIX = "_AUTH"
FRESHNESS_BITS = 8                # truncated freshness sent (SecOC profile 1)
FRESHNESS_MODULO = 1 << FRESHNESS_BITS
MAX_WINDOW = FRESHNESS_MODULO - 1  # the largest jump 8 bits can tell
DEFAULT_WINDOW = MAX_WINDOW        # frames of one id that may be lost in a row and still be accepted
SYNC_PREFIX = "SECOC_SYNC_"       # SECOC_SYNC_<node>: a stream's full freshness (module docstring)
SYNC_PERIOD_MS = 1000             # each stream's full freshness at least this often
BACKOFF_BURST = 16                # MAC failures a stream may have before its verification backs off
BACKOFF_REFILL_TICKS = TICKS_PER_S  # then one more check every second
TIME_MAC = "SYNC_MAC"             # the SYNC's cryptographic PDU
TIME_JUMP_BURST = 4               # checks of a tick jump (a restarted master) before they back off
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


def is_time_frame(spec: FrameSpec) -> bool:
    """SYNC, SYNC_MAC and the TICK_DONE frames: their counter is the tick (bus/catalogue.py)."""
    return spec.counter_index is not None and spec.signals[spec.counter_index].name == "TICK"


def secured_spec(catalogue: Catalogue, spec: FrameSpec) -> FrameSpec | None:
    """The authenticated twin of command frame ``spec`` (``<name>_AUTH``), None when ``spec`` is not
    secured (time frames: ``time_twin``). ValueError when the DBC's twin does not carry the plain
    frame's payload at the expected id."""
    twin = catalogue.by_name.get(spec.name + AUTH_SUFFIX)
    if twin is None or is_time_frame(spec):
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


@functools.cache
def sync_streams(catalogue: Catalogue) -> dict[str, tuple[FrameSpec, int]]:
    """Secured frame name -> (its SECOC_SYNC_<node> frame, its STREAM value), from the DBC's value
    tables; ValueError for a sync frame whose layout or table is not the expected one."""
    out: dict[str, tuple[FrameSpec, int]] = {}
    for spec in catalogue.by_id.values():
        if not spec.name.startswith(SYNC_PREFIX):
            continue
        if not spec.has_mac or spec.payload_names != ("STREAM", "FV_HIGH"):
            raise ValueError(f"{catalogue.db_path.name}: {spec.name}: expected STREAM, FV_HIGH, FRESHNESS, MAC")
        choices = catalogue.db.get_message_by_frame_id(spec.frame_id).get_signal_by_name("STREAM").choices or {}
        for value, name in choices.items():
            if secured_spec(catalogue, catalogue[str(name)]) is None:
                raise ValueError(f"{catalogue.db_path.name}: {spec.name}: STREAM {value} names {name}, "
                                 "which is not a secured frame")
            out[str(name)] = (spec, int(value))
    return out


class Authenticator:
    """Sends one secured frame id: ``frame(*payload)`` (raw payload in DBC order, as
    ``Transmitter.frame``) builds the ``_AUTH`` twin with the next freshness value and its MAC;
    ``send(send, *payload)`` sends it and, once a second, the stream's sync frame after it."""

    __slots__ = ("spec", "data_id", "key", "freshness", "_pack", "_sync", "_sync_every", "_sync_phase")

    def __init__(self, twin: FrameSpec, data_id: int, config: SecOcConfig,
                 sync: tuple[FrameSpec, int] | None = None, cycle_ms: int = SYNC_PERIOD_MS) -> None:
        self.spec = twin
        self.data_id = data_id                # the plain frame's id
        self.key = config.key
        self.freshness = 0                    # full value of the last frame sent
        self._pack = twin.pack_c              # -> authentic PDU | truncated freshness
        self._sync = sync
        self._sync_every = max(1, SYNC_PERIOD_MS // max(1, cycle_ms))     # frames between two syncs
        self._sync_phase = 0 if sync is None else sync[1] % self._sync_every   # streams of a node apart

    def frame(self, *payload: int) -> Frame:
        self.freshness += 1
        p = self._pack(self.freshness & (FRESHNESS_MODULO - 1), *payload)
        return Frame(self.spec.frame_id, p + tag(self.key, self.data_id, p[:-1], self.freshness))

    def sync_frame(self) -> Frame:
        """The stream's SECOC_SYNC frame: its full freshness (that of the last frame sent)."""
        spec, stream = self._sync
        full = self.freshness
        p = spec.pack_c(full & (FRESHNESS_MODULO - 1), stream, full >> FRESHNESS_BITS)
        return Frame(spec.frame_id, p + tag(self.key, spec.frame_id, p[:-1], full))

    def send(self, send: Callable[[can.Message], None], *payload: int) -> None:
        send(self.frame(*payload))
        if self._sync is not None and (self.freshness + self._sync_phase) % self._sync_every == 0:
            send(self.sync_frame())


def sender(catalogue: Catalogue, name: str, config: SecOcConfig | None):
    """What a node sends frame ``name`` with: a Transmitter (SecOC off, or a frame it does not
    secure), else the Authenticator of its ``_AUTH`` twin. Both have ``frame(*payload)``; send
    with ``send_frame`` (an Authenticator adds the stream's syncs)."""
    spec = catalogue[name]
    twin = secured_spec(catalogue, spec) if config is not None else None
    if twin is None:
        return Transmitter(spec)
    cycle = catalogue.db.get_message_by_name(name).cycle_time or SYNC_PERIOD_MS
    return Authenticator(twin, spec.frame_id, config, sync_streams(catalogue).get(name), cycle)


def send_frame(send: Callable[[can.Message], None], tx, *payload: int) -> None:
    """``send(tx.frame(*payload))``, and an Authenticator's sync frame when one is due."""
    if tx.__class__ is Authenticator:
        tx.send(send, *payload)
    else:
        send(tx.frame(*payload))


class _Stream:
    """A receiver's state of one secured stream."""
    __slots__ = ("last", "failures", "stale", "fail_base", "fail_tick", "tokens", "refill_tick", "ok_tick", "skipped",
                 "out_of_step", "resyncs", "backoffs")

    def __init__(self) -> None:
        self.last = 0                # full freshness of the last accepted frame (or sync)
        self.failures = 0            # bad_mac since then, not judged yet
        self.stale = 0               # stale_freshness since then, not judged yet
        self.fail_base = 0           # ``last`` when the first of them came
        self.fail_tick = 0           # and the tick it came
        self.tokens = BACKOFF_BURST  # MAC checks that may still fail before backing off
        self.refill_tick = 0
        self.ok_tick = -1            # tick of the last accepted frame or sync (-1: none yet)
        self.skipped = 0             # freshness values passed over by an accepted frame or sync
        self.out_of_step = 0         # of them, frames that came and were refused while out of step
        self.resyncs = 0             # syncs that brought the receiver back in step
        self.backoffs = 0            # times the bucket ran empty

    @property
    def lost(self) -> int:
        """Frames of the stream that never came (or came and were judged forgeries)."""
        return self.skipped - self.out_of_step


class Verifier:
    """One listener's freshness state for the secured streams and the time frames. ``tick`` is the
    listener's clock (bus/host.py sets it every SYNC): the back-off buckets refill on it."""

    def __init__(self, config: SecOcConfig, rejects: Counter | None = None) -> None:
        self.key = config.key
        self.window = config.window
        self.rejects: Counter = rejects if rejects is not None else Counter()
        self.streams: dict[int, _Stream] = {}     # twin id -> state
        self.tick = 0
        self.time_last = -1                       # the last tick run on an authenticated SYNC
        self._time_mac: bytes | None = None       # the SYNC_MAC received since the last SYNC
        self._jumps = _Stream()
        self._jumps.tokens = TIME_JUMP_BURST

    @property
    def last(self) -> dict[int, int]:
        """Twin id -> full freshness of the last accepted frame."""
        return {i: s.last for i, s in self.streams.items()}

    def _stream(self, twin_id: int) -> _Stream:
        s = self.streams.get(twin_id)
        if s is None:
            s = self.streams[twin_id] = _Stream()
        return s

    def _may_check(self, s: _Stream, burst: int = BACKOFF_BURST) -> bool:
        """Whether a MAC of this stream may be checked now (its bucket refilled to the tick)."""
        if s.tokens < burst:
            gained = (self.tick - s.refill_tick) // BACKOFF_REFILL_TICKS
            if gained > 0:
                s.tokens = min(burst, s.tokens + gained)
                s.refill_tick += gained * BACKOFF_REFILL_TICKS
        return s.tokens > 0

    def _failed(self, s: _Stream, burst: int = BACKOFF_BURST) -> None:
        if s.tokens == burst:
            s.refill_tick = self.tick
        s.tokens -= 1
        if s.tokens == 0:
            s.backoffs += 1

    def verify(self, twin_id: int, data_id: int, data: bytes) -> str | None:
        """None (and the freshness moved on) when the frame is fresh and its MAC right, else the
        reason: ``stale_freshness``, ``backoff`` or ``bad_mac``. ``data`` has the twin's length."""
        s = self.streams.get(twin_id) or self._stream(twin_id)
        last = s.last
        received = data[-MAC_BYTES - 1]
        fresh = (last & ~(FRESHNESS_MODULO - 1)) | received
        if fresh <= last:
            fresh += FRESHNESS_MODULO
        if fresh - last > self.window:
            self._pending(s).stale += 1
            return "stale_freshness"
        if s.tokens < BACKOFF_BURST and not self._may_check(s):
            return "backoff"
        if not hmac.compare_digest(tag(self.key, data_id, data[:-MAC_BYTES - 1], fresh), data[-MAC_BYTES:]):
            self._pending(s).failures += 1
            self._failed(s)
            return "bad_mac"
        if s.failures or s.stale:
            self._judge(s, fresh)
        s.skipped += fresh - last - 1
        s.last, s.ok_tick = fresh, self.tick
        return None

    def _pending(self, s: _Stream) -> _Stream:
        if not (s.failures or s.stale):
            s.fail_base, s.fail_tick = s.last, self.tick
        return s

    def _judge(self, s: _Stream, fresh: int) -> None:
        """The refusals since ``s.fail_base``, now that the stream is at ``fresh``: if that is beyond
        the window, up to that many were the sender's own frames, out of step (moved to
        ``out_of_step`` and their tokens given back); the rest stay forgeries (or replays)."""
        span = fresh - s.fail_base
        if span > self.window:
            stale = min(s.stale, span)
            mac = min(s.failures, span - stale)
            for reason, n in (("stale_freshness", stale), ("bad_mac", mac)):
                if n:
                    self.rejects[reason] -= n
                    if self.rejects[reason] <= 0:
                        del self.rejects[reason]
            if stale + mac:
                self.rejects["out_of_step"] += stale + mac
                s.out_of_step += stale + mac
            s.tokens = min(BACKOFF_BURST, s.tokens + mac)
        s.failures = s.stale = 0

    def unjudged(self, max_age_ticks: int = 2 * SYNC_PERIOD_MS // TICK_MS) -> int:
        """bad_mac refusals not judged yet that a sync may still show out of step: those that began
        at most ``max_age_ticks`` ago (two sync periods; older ones would have had their sync)."""
        return sum(s.failures for s in self.streams.values() if self.tick - s.fail_tick <= max_age_ticks)

    def resync(self, sync_id: int, twin_id: int, data: bytes, full: int) -> str | None:
        """A stream's sync frame carrying its full freshness ``full``: taken when ahead and
        authentic (None), else ``backoff`` / ``bad_mac``; one not ahead changes nothing (None)."""
        s = self.streams.get(twin_id)
        if s is None or full <= s.last:       # a stream this listener never received, or no news
            return None
        if not self._may_check(s):
            return "backoff"
        if not hmac.compare_digest(tag(self.key, sync_id, data[:-MAC_BYTES - 1], full), data[-MAC_BYTES:]):
            self._failed(s)
            return "bad_mac"
        if full - s.last > self.window:
            s.resyncs += 1                    # it was out of step: back in step now
        if (s.failures or s.stale) and full - s.fail_base > self.window:
            self._judge(s, full)
        s.skipped += full - s.last
        s.last, s.ok_tick = full, self.tick
        return None

    # -- time frames ---------------------------------------------------------------------------
    def note_time_mac(self, data: bytes) -> None:
        """A SYNC_MAC frame (its length checked): kept for the SYNC that follows it."""
        self._time_mac = bytes(data)

    def verify_sync(self, tick: int, sync_payload: bytes) -> str | None:
        """None when SYNC(``tick``) may run: the SYNC_MAC just before it carries this tick and its
        MAC over (SYNC id | ``sync_payload`` | tick) matches, and the tick is ahead of the last run."""
        mac_frame, self._time_mac = self._time_mac, None
        if mac_frame is None or int.from_bytes(mac_frame[:4], "little") != tick:
            return "unauthenticated"
        if tick <= self.time_last:
            return "stale_freshness"
        jump = tick != self.time_last + 1
        if jump and self._jumps.tokens < TIME_JUMP_BURST and not self._may_check(self._jumps, TIME_JUMP_BURST):
            return "backoff"
        if not hmac.compare_digest(tag(self.key, SYNC_ID, sync_payload, tick), mac_frame[-MAC_BYTES:]):
            if jump:
                self._failed(self._jumps, TIME_JUMP_BURST)
            return "bad_mac"
        self.time_last = tick
        return None

    def tick_done_authentic(self, plain_id: int, data: bytes) -> bool:
        """A TICK_DONE_<host>_AUTH's MAC over (the plain TICK_DONE id | tick bytes | tick)."""
        tick = int.from_bytes(data[:4], "little")
        return hmac.compare_digest(tag(self.key, plain_id, data[:4], tick), data[-MAC_BYTES:])


class TimeAuthenticator:
    """Sends an authenticated time frame: ``frame_with_counter(tick)`` (as a Transmitter's) gives
    ``spec`` (SYNC_MAC or a TICK_DONE twin) with the tick and the MAC over (``data_id`` | tick | tick)."""

    __slots__ = ("spec", "data_id", "key")

    def __init__(self, spec: FrameSpec, data_id: int, config: SecOcConfig) -> None:
        self.spec, self.data_id, self.key = spec, data_id, config.key

    def frame_with_counter(self, tick: int) -> Frame:
        p = self.spec.pack(tick)
        return Frame(self.spec.frame_id, p + tag(self.key, self.data_id, p, tick))


def time_twin(catalogue: Catalogue, spec: FrameSpec) -> FrameSpec:
    """The authenticated twin of a TICK_DONE frame (``<name>_AUTH``, 32-bit TICK then MAC)."""
    twin = catalogue.by_name.get(spec.name + AUTH_SUFFIX)
    if twin is None or not twin.has_mac or twin.field_names != ("TICK",):
        raise ValueError(f"{catalogue.db_path.name}: {spec.name} needs an authenticated twin {spec.name}{AUTH_SUFFIX} "
                         "(TICK, MAC) for SecOC")
    return twin


def time_sender(catalogue: Catalogue, name: str, config: SecOcConfig | None):
    """What a host sends TICK_DONE ``name`` with (``frame_with_counter(tick)``), and the time
    master its SYNC_MAC (``name`` = "SYNC": None when SecOC is off)."""
    spec = catalogue[name]
    if config is None:
        return None if spec.frame_id == SYNC_ID else Transmitter(spec)
    if spec.frame_id == SYNC_ID:
        return TimeAuthenticator(catalogue[TIME_MAC], SYNC_ID, config)
    return TimeAuthenticator(time_twin(catalogue, spec), spec.frame_id, config)


def _classic(msg: can.Message, length: int, rejects) -> bytes | None:
    if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd:
        rejects["not_classic"] += 1
        return None
    data = bytes(msg.data)
    if len(data) != length or msg.dlc != length:
        rejects["wrong_length"] += 1
        return None
    return data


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
        data = _classic(msg, length, rejects)
        if data is None:
            return None
        reason = verify(twin_id, data_id, data)
        if reason is not None:
            rejects[reason] += 1
            return None
        fields = layout_check(msg)
        return None if fields is None else tuple(fields[i] for i in order)
    return check


def make_sync_check(catalogue: Catalogue, spec: FrameSpec, verifier: Verifier, rejects) -> Callable:
    """The check of a SECOC_SYNC frame: the stream it names re-synchronised when it is ahead and
    authentic (``Verifier.resync``); never any fields (no node subscribes to it)."""
    streams = {index: catalogue[name + AUTH_SUFFIX].frame_id
               for name, (sync, index) in sync_streams(catalogue).items() if sync is spec}
    unpack, sync_id = spec.unpack, spec.frame_id

    def check(msg: can.Message) -> None:
        data = _classic(msg, spec.length, rejects)
        if data is None:
            return None
        stream, high, low = unpack(data)
        twin_id = streams.get(stream)
        if twin_id is None:
            rejects["out_of_range"] += 1
            return None
        reason = verifier.resync(sync_id, twin_id, data, (high << FRESHNESS_BITS) | low)
        if reason is not None:
            rejects[reason] += 1
        return None
    return check


def make_time_checks(catalogue: Catalogue, verifier: Verifier, rejects) -> dict[int, Callable]:
    """Frame id -> check, for SYNC and SYNC_MAC at a listener with SecOC on: SYNC_MAC is kept, and
    SYNC (length and CRC checked) gives its fields only when ``Verifier.verify_sync`` passes it."""
    sync, mac = catalogue.by_id[SYNC_ID], catalogue[TIME_MAC]
    decode, payload_len = sync.decode, sync.length - 1

    def check_mac(msg: can.Message) -> None:
        data = _classic(msg, mac.length, rejects)
        if data is not None:
            verifier.note_time_mac(data)
        return None

    def check_sync(msg: can.Message) -> tuple | None:
        data = _classic(msg, sync.length, rejects)
        if data is None:
            return None
        fields = decode(data)
        if fields.__class__ is not tuple:
            rejects["bad_crc"] += 1
            return None
        reason = verifier.verify_sync(fields[sync.counter_index], data[:payload_len])
        if reason is not None:
            rejects[reason] += 1
            return None
        return fields
    return {sync.frame_id: check_sync, mac.frame_id: check_mac}


def refuse_unauthenticated(rejects) -> Callable[[can.Message], None]:
    """The check of a secured frame's plain id when SecOC is on: refused, counted ``unauthenticated``."""
    def check(msg: can.Message) -> None:
        rejects["unauthenticated"] += 1
        return None
    return check


def listened_ids(catalogue: Catalogue) -> frozenset[int]:
    """What every host with SecOC on listens to besides its nodes' frames: SYNC_MAC and the syncs."""
    return frozenset({catalogue[TIME_MAC].frame_id} | {s.frame_id for s, _i in sync_streams(catalogue).values()})
