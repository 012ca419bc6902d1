"""The frame catalogue: `bus/adcs.dbc` read by cantools, with hot-path codecs compiled from it.

cantools is the reference reader of the DBC (it is what viewers and C generators use). For the
5 ms hot path, each message gets generated functions working on *raw* integers (the firmware is
integer-only, so scaling stays with the tools), with its id, layout, CRC seed and limits written
in as constants:

    pack_c(counter, *payload) -> bytes   # counter inserted, CRC byte appended
    unpack(data) -> tuple                # every signal but CRC, in DBC order
    decode(data) -> tuple | int          # length and CRC checked, then unpack; int = reject reason
    make_frame(tx)(*payload) -> Frame    # a transmitter's next frame, in one call (bus/transmitter.py)
    make_check(rx)(msg) -> tuple | None  # every reception check, in one call (bus/receiver.py)

Fields by name, never by position: a handler gets the decoded tuple and reads it through
``spec.getter("MODE", "SETPOINT")`` (an ``operator.itemgetter`` of those signals' positions, made once
from the DBC: one C call on the hot path, and a DBC reorder moves the positions with it); a sender
states the payload order it passes with ``spec.expect_payload(...)`` at construction.

Layout rules checked at load (a clear error if the DBC breaks them): Intel byte order,
classic frames (DLC <= 8), a ``CRC`` signal when present is the 8-bit last byte, the alive
counter is the ``COUNTER`` signal (or ``TICK`` for SYNC and tick-done frames).
Authenticated frames (bus/secoc.py) end in ``FRESHNESS`` (8 bits, their counter; the authenticated
time frames: ``TICK``, 32 bits, their full freshness) then ``MAC`` (the 24-bit last three bytes, left
out of the fields as the CRC is); the codecs here pack and unpack
them (``pack`` gives every byte before the MAC), but their sequence check and their MAC are
bus/secoc.py's (it holds the key and the full freshness value), and a Transmitter cannot send them.
tests/bus/test_catalogue.py proves the generated codecs agree with cantools bit for bit.
"""
from __future__ import annotations

import functools
import operator
from dataclasses import dataclass
from pathlib import Path

import can
import cantools

from bus.frame import Frame
from bus.integrity import CRC8_TABLE, CRC8_XOR_OUT, crc_seed, follows_candidate

DBC_PATH = Path(__file__).with_name("adcs.dbc")
COUNTER_NAMES = ("COUNTER", "TICK", "FRESHNESS")
MAC_BYTES = 3                     # SecOC truncated MAC: the last 24 bits of an authenticated frame
WRONG_LENGTH, BAD_CRC = 1, 2      # decode() results that are not fields


@dataclass(frozen=True)
class SignalSpec:
    """One signal of a frame: bit layout, raw limits, and physical = raw * scale + offset in unit."""
    name: str
    start: int
    length: int
    signed: bool
    raw_min: int          # from the DBC [min|max] converted to raw
    raw_max: int
    scale: float
    offset: float
    unit: str


@dataclass(frozen=True)
class FrameSpec:
    """One message of the catalogue, with its compiled raw codecs."""
    name: str
    frame_id: int
    length: int
    signals: tuple[SignalSpec, ...]     # all but CRC, DBC order (= unpack order)
    has_crc: bool
    has_mac: bool                      # an authenticated frame (bus/secoc.py): FRESHNESS then MAC last
    counter_index: int | None          # index of the alive counter in unpack()'s tuple
    counter_modulo: int
    range_checks: tuple[tuple[int, int, int], ...]   # (index, raw_min, raw_max) narrower than the field
    pack: object                       # pack(*fields in DBC order, CRC excluded) -> bytes
    pack_c: object                     # pack_c(counter, *payload) -> bytes
    unpack: object                     # unpack(data) -> tuple of raw ints
    decode: object                     # decode(data) -> tuple, or WRONG_LENGTH / BAD_CRC (ints)
    make_frame: object                 # make_frame(transmitter) -> frame(*payload): counter + 1, packed
    make_frame_with_counter: object    # ... -> frame(counter, *payload) (SYNC, tick-done: the tick)
    make_check: object                 # make_check(receiver) -> check(msg) -> fields or None (counted)

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.signals)

    @property
    def payload_names(self) -> tuple[str, ...]:
        return tuple(s.name for i, s in enumerate(self.signals) if i != self.counter_index)

    def index(self, name: str) -> int:
        """Position of signal ``name`` in the decoded tuple (``unpack``, ``decode``, a check's result)."""
        for i, s in enumerate(self.signals):
            if s.name == name:
                return i
        raise KeyError(f"{self.name} has no signal {name!r} (it has {', '.join(self.field_names)})")

    def getter(self, *names: str):
        """The named fields of a decoded tuple, in the order named, in one call: one name gives the
        value, several a tuple (``operator.itemgetter`` of their positions, from the DBC)."""
        if not names:
            raise ValueError(f"{self.name}: getter() needs at least one signal name")
        return operator.itemgetter(*(self.index(n) for n in names))

    def expect_payload(self, *names: str) -> None:
        """Refuse a DBC whose payload (counter and CRC excluded) is not ``names`` in this order: a
        sender passes ``Transmitter.frame(*payload)`` positionally and says here what it passes."""
        if self.payload_names != names:
            raise ValueError(f"{self.name}: the sender passes {', '.join(names)}; the DBC's payload is "
                             f"{', '.join(self.payload_names)}")

    def signal(self, name: str) -> SignalSpec:
        """The signal ``name`` (CRC excluded): its layout, raw limits, scale and unit from the DBC."""
        for s in self.signals:
            if s.name == name:
                return s
        raise KeyError(f"{self.name} has no signal {name!r} (it has {', '.join(self.field_names)})")

    def message(self, *fields: int) -> Frame:
        """A frame from all non-CRC fields in DBC order (tools and tests; nodes use Transmitter)."""
        return Frame(self.frame_id, self.pack(*fields))


def _raw_bounds(sig) -> tuple[int, int]:
    lo_field = -(1 << (sig.length - 1)) if sig.is_signed else 0
    hi_field = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    lo = lo_field if sig.minimum is None else round((sig.minimum - sig.offset) / sig.scale)
    hi = hi_field if sig.maximum is None else round((sig.maximum - sig.offset) / sig.scale)
    return max(lo, lo_field), min(hi, hi_field)


def _compile(msg) -> FrameSpec:
    where = f"{DBC_PATH.name}: message {msg.name} (0x{msg.frame_id:03X})"
    if msg.is_extended_frame or msg.length > 8:
        raise ValueError(f"{where}: must be a classic 11-bit frame of at most 8 bytes")
    sigs, has_crc, has_mac = [], False, False
    for s in msg.signals:
        if s.byte_order != "little_endian":
            raise ValueError(f"{where}: signal {s.name} must be Intel (little endian)")
        if s.name == "CRC":
            if s.start != 8 * (msg.length - 1) or s.length != 8:
                raise ValueError(f"{where}: CRC must be the 8-bit last byte, found start {s.start} length {s.length}")
            has_crc = True
            continue
        if s.name == "MAC":
            if s.start != 8 * (msg.length - MAC_BYTES) or s.length != 8 * MAC_BYTES or s.is_signed:
                raise ValueError(f"{where}: MAC must be the unsigned 24-bit last three bytes, found start "
                                 f"{s.start} length {s.length}")
            has_mac = True
            continue
        lo, hi = _raw_bounds(s)
        sigs.append(SignalSpec(s.name, s.start, s.length, s.is_signed, lo, hi, s.scale, s.offset, s.unit or ""))
    counter_index = next((i for i, s in enumerate(sigs) if s.name in COUNTER_NAMES), None)
    if counter_index is None:
        raise ValueError(f"{where}: needs an alive counter signal named COUNTER (or TICK)")
    counter = sigs[counter_index]
    full_tick = counter.name == "TICK" and counter.length == 32      # a time frame: its tick is its freshness
    if has_mac and (has_crc or counter.name not in ("FRESHNESS", "TICK") or (counter.length != 8 and not full_tick)
                    or counter.start + counter.length != 8 * (msg.length - MAC_BYTES)):
        raise ValueError(f"{where}: an authenticated frame carries no CRC and an 8-bit FRESHNESS (a time frame: "
                         "its 32-bit TICK) just before its MAC (bus/secoc.py)")
    if counter.name == "FRESHNESS" and not has_mac:
        raise ValueError(f"{where}: FRESHNESS belongs to an authenticated frame, which ends in a MAC")
    modulo = 1 << counter.length
    range_checks = tuple(
        (i, s.raw_min, s.raw_max) for i, s in enumerate(sigs)
        if (s.raw_min, s.raw_max) != ((-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.signed
                                      else (0, (1 << s.length) - 1)))
    names = [f"f{i}" for i in range(len(sigs))]
    payload_len = msg.length - 1 if has_crc else msg.length - MAC_BYTES if has_mac else msg.length
    seed = crc_seed(msg.frame_id)

    def crc_expr(var: str, n: int) -> str:          # the CRC table walk, unrolled
        expr = str(seed)
        for i in range(n):
            expr = f"T[{expr} ^ {var}[{i}]]"
        return expr

    terms = " | ".join(f"(({n} & {(1 << s.length) - 1:#x}) << {s.start})" for n, s in zip(names, sigs))
    body = [f"    p = ({terms}).to_bytes({payload_len}, 'little')"]
    body += [f"    return p + BYTE[{crc_expr('p', payload_len)} ^ {CRC8_XOR_OUT}]"] if has_crc else ["    return p"]
    payload_names = [n for i, n in enumerate(names) if i != counter_index]
    src = [f"def pack({', '.join(names)}):", *body, "",
           f"def pack_c({', '.join([names[counter_index]] + payload_names)}):", *body, ""]
    unpack = ["    v = int.from_bytes(data, 'little')"]
    for n, s in zip(names, sigs):
        unpack.append(f"    {n} = (v >> {s.start}) & {(1 << s.length) - 1:#x}")
        if s.signed:
            unpack.append(f"    if {n} & {1 << (s.length - 1):#x}: {n} -= {1 << s.length:#x}")
    unpack.append(f"    return ({', '.join(names)},)")
    src += ["def unpack(data):", *unpack, ""]
    # decode: length, CRC and unpack in one call; an int result is the reason for rejecting
    src += ["def decode(data):", f"    if len(data) != {msg.length}: return WRONG_LENGTH"]
    if has_crc:
        src += [f"    if {crc_expr('data', payload_len)} ^ {CRC8_XOR_OUT} != data[{payload_len}]: return BAD_CRC"]
    src += unpack
    # the sending side, one call a frame: the transmitter's alive counter, the payload, the frame
    cname = names[counter_index]
    mod = f"& {modulo - 1}" if modulo & (modulo - 1) == 0 else f"% {modulo}"
    packed = [f"    {line}" for line in body[:-1]]
    last = body[-1].replace("    return ", "")
    for maker, args, first in (("make_frame", payload_names, f"        {cname} = tx.counter = (tx.counter + 1) {mod}"),
                               ("make_frame_with_counter", [cname] + payload_names,
                                f"        {cname} = tx.counter = {cname} {mod}")):
        if has_mac:             # the MAC needs the key: bus/secoc.py Authenticator builds these frames
            src += [f"def {maker}(tx):", f"    def frame(*payload):",
                    f"        raise TypeError('{msg.name} is authenticated: send it with bus/secoc.py Authenticator')",
                    "    return frame", ""]
            continue
        src += [f"def {maker}(tx):", f"    def frame({', '.join(args)}):", first, *packed,
                f"        return Frame({msg.frame_id}, {last})", "    return frame", ""]
    # the receiving side, one call a frame: every check of bus/receiver.py in its order, the
    # listener's counters and alive-counter state bound in (make_check(receiver) -> check(msg))
    src += ["def make_check(rx):", "    rejects = rx.rejects", "    last_counter = rx._last_counter",
            "    pending_tick = rx._pending_tick",
            "    def check(msg):",
            "        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.is_fd:",
            "            rejects['not_classic'] += 1", "            return None",
            "        data = msg.data",
            f"        if len(data) != {msg.length}:", "            rejects['wrong_length'] += 1", "            return None"]
    if has_crc:
        src += [f"        if {crc_expr('data', payload_len)} ^ {CRC8_XOR_OUT} != data[{payload_len}]:",
                "            rejects['bad_crc'] += 1", "            return None"]
    src += [f"        if msg.dlc != {msg.length}:", "            rejects['wrong_length'] += 1", "            return None"]
    src += ["    " + line for line in unpack[:-1]]
    if not has_mac:             # an authenticated frame's freshness is bus/secoc.py's (the full value)
        src += [f"        last = last_counter.get({msg.frame_id})",
                f"        if last is not None and ({cname} - last) {mod} != 1:",
                f"            if {cname} == last:", "                rejects['counter_repeated'] += 1", "                return None"]
        # a jump (a lost frame's successor, a stale, replayed or forged frame) is dropped and held as a
        # candidate; the sequence moves only when the next frame follows the candidate (two in a row:
        # a sender that restarted, or frames lost; a time frame: RESYNC_FRAMES in a row), so one stale
        # frame never moves it (bus/integrity.py)
        if sigs[counter_index].name == "TICK":      # a time frame: RESYNC_FRAMES in a row (bus/integrity.py)
            src += [f"            if not follows_candidate(pending_tick, {msg.frame_id}, {cname}):",
                    "                rejects['tick_out_of_window'] += 1", "                return None"]
        else:
            src += [f"            if ({cname} - pending_tick.get({msg.frame_id}, {cname})) {mod} != 1:",
                    f"                pending_tick[{msg.frame_id}] = {cname}",
                    "                rejects['counter_skipped'] += 1", "                return None",
                    f"            del pending_tick[{msg.frame_id}]      # two in a row: re-synchronised"]
        src += ["        elif pending_tick:", f"            pending_tick.pop({msg.frame_id}, None)     # in sequence again"]
        src += [f"        last_counter[{msg.frame_id}] = {cname}     # intact and in sequence, even if its content is bad"]
    for index, lo, hi in range_checks:
        src += [f"        if not {lo} <= {names[index]} <= {hi}:", "            rejects['out_of_range'] += 1",
                "            return None"]
    src += ["        rx.accepted += 1", f"        return ({', '.join(names)},)", "    return check", ""]
    namespace = {"T": CRC8_TABLE, "BYTE": [bytes((i,)) for i in range(256)], "Frame": Frame,
                 "follows_candidate": follows_candidate,
                 "WRONG_LENGTH": WRONG_LENGTH, "BAD_CRC": BAD_CRC}
    exec(compile("\n".join(src), f"<codec {msg.name}>", "exec"), namespace)  # generated from the DBC above
    return FrameSpec(msg.name, msg.frame_id, msg.length, tuple(sigs), has_crc, has_mac, counter_index, modulo,
                     range_checks, namespace["pack"], namespace["pack_c"], namespace["unpack"],
                     namespace["decode"], namespace["make_frame"], namespace["make_frame_with_counter"],
                     namespace["make_check"])


class Catalogue:
    """All frames of the DBC, by id and by name."""

    def __init__(self, dbc_path: Path | str = DBC_PATH) -> None:
        path = Path(dbc_path)
        if not path.is_file():
            raise FileNotFoundError(f"frame catalogue not found: {path} (expected a DBC file)")
        self.db_path = path
        self.db = cantools.database.load_file(str(path))
        self.by_id: dict[int, FrameSpec] = {}
        self.by_name: dict[str, FrameSpec] = {}
        for msg in self.db.messages:
            spec = _compile(msg)
            self.by_id[spec.frame_id] = spec
            self.by_name[spec.name] = spec

    def __getitem__(self, name: str) -> FrameSpec:
        try:
            return self.by_name[name]
        except KeyError:
            raise KeyError(f"no frame named {name!r} in the catalogue") from None

    def decode_physical(self, msg: can.Message) -> tuple[str, dict[str, float]]:
        """Name and scaled signals of a frame (tools only): cantools does the scaling."""
        m = self.db.get_message_by_frame_id(msg.arbitration_id)
        return m.name, m.decode(bytes(msg.data), decode_choices=True)


@functools.cache
def default_catalogue() -> Catalogue:
    """The project's catalogue, loaded once per process."""
    return Catalogue()
