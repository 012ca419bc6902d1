"""Length on the wire of a classic CAN 2.0A data frame, in bits, with its actual bit stuffing.

Fields and their lengths (Bosch, CAN Specification 2.0, 1991, part A section 3.1.1 "Data Frame";
ISO 11898-1:2015 section 10.4.2):

    SOF 1 | identifier 11 | RTR 1 | IDE 1 | r0 1 | DLC 4 | data 8n | CRC sequence 15 |
    CRC delimiter 1 | ACK slot 1 | ACK delimiter 1 | EOF 7 | intermission (IFS) 3

so 47 + 8n bits before stuffing. Bit stuffing (CAN 2.0A section 5 "Bit Stream Coding"; ISO
11898-1 section 10.5) covers SOF through the CRC sequence, 34 + 8n bits: after five equal bits in
a row the transmitter inserts one of the opposite value, which counts towards the next run. The
CRC is CRC-15, generator x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1 (0x4599), register
initialised to 0, over the unstuffed SOF, arbitration, control and data fields (CAN 2.0A section
3.1.1, "CRC Field"). Identifiers, DLC and data bytes go most significant bit first.

``frame_bits`` is the *actual* length of one frame: its bits are built, its CRC computed and its
stuff bits counted, with byte-wise tables (a CRC-15 table, and a table of the stuffing state over
1- to 8-bit chunks), so one frame costs about a dozen table look-ups; ``frame_bits_packed`` (data
bytes end to end) and ``frame_bits_many`` (data padded to 8 bytes a row) do the same for arrays
of frames with numpy, the 19 header bits' CRC and stuffing taken from a table per (id, DLC).
``WORST_BITS[n]`` is the worst case, 47 + 8n + floor((34 + 8n - 1) / 4) (Davis, Burns, Bril,
Lukkien, Real-Time Systems 35, 2007, eq. 1): 135 bits for 8 data bytes, an upper bound of every
actual length (tests/bus/test_arbitration.py).
"""
from __future__ import annotations

import numpy as np

CRC15_POLY = 0x4599
FIXED_BITS = 47                 # the frame without data and without stuff bits
STUFFED_FIXED_BITS = 34         # SOF .. CRC sequence without data: the part stuffing applies to
WORST_BITS = tuple(FIXED_BITS + 8 * n + (STUFFED_FIXED_BITS + 8 * n - 1) // 4 for n in range(9))


def _crc15_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 7
        for _ in range(8):
            crc = ((crc << 1) ^ CRC15_POLY) if crc & 0x4000 else crc << 1
            crc &= 0x7FFF
        table.append(crc)
    return tuple(table)


CRC15_TABLE = _crc15_table()

# Stuffing state: 0 before SOF (no bit sent yet), else 1 + 5 * last_bit + (run - 1), run 1..5.
# _STUFF[k][state * 2**k + chunk] = new_state * 16 + stuff bits inserted, for a k-bit chunk sent
# most significant bit first.
N_STATES = 11


def _step_bit(state: int, bit: int) -> tuple[int, int]:
    if state == 0:
        return 1 + 5 * bit, 0
    last, run = divmod(state - 1, 5)
    run += 1
    if bit != last:
        return 1 + 5 * bit, 0
    run += 1
    if run == 5:                         # five equal bits: a stuff bit of the other value follows
        return 1 + 5 * (1 - bit), 1     # ...and starts a run of one
    return 1 + 5 * bit + run - 1, 0


def _stuff_tables() -> tuple[tuple[int, ...], ...]:
    tables: list[tuple[int, ...]] = [()]
    for k in range(1, 9):
        table = []
        for state in range(N_STATES):
            for chunk in range(1 << k):
                s, stuffed = state, 0
                for i in range(k - 1, -1, -1):
                    s, inserted = _step_bit(s, (chunk >> i) & 1)
                    stuffed += inserted
                table.append(s * 16 + stuffed)
        tables.append(tuple(table))
    return tuple(tables)


_STUFF = _stuff_tables()


def crc15(frame_id: int, data: bytes) -> int:
    """CRC-15 of a standard data frame's SOF, identifier, RTR, IDE, r0, DLC and data bits."""
    table = CRC15_TABLE
    header = (frame_id & 0x7FF) << 7 | len(data)      # 5 leading zeros + SOF 0: a zero CRC register ignores them
    crc = 0
    for byte in (header >> 16, (header >> 8) & 0xFF, header & 0xFF, *data):
        crc = ((crc << 8) & 0x7FFF) ^ table[((crc >> 7) ^ byte) & 0xFF]
    return crc


def frame_bits(frame_id: int, data: bytes) -> int:
    """Actual length in bits of a standard-id data frame (0..8 data bytes), interframe space included."""
    n = len(data)
    if n > 8:
        raise ValueError(f"a classic CAN frame has at most 8 data bytes, got {n}")
    header = (frame_id & 0x7FF) << 7 | n                  # identifier, RTR 0, IDE 0, r0 0, DLC: 18 bits
    crc = crc15(frame_id, data)
    stuff = _STUFF
    s = stuff[3][(header >> 16) & 0x3]                    # SOF 0 then the top 2 identifier bits
    total = s & 15
    for k, chunk in ((8, (header >> 8) & 0xFF), (8, header & 0xFF), *((8, b) for b in data),
                     (8, crc >> 7), (7, crc & 0x7F)):
        s = stuff[k][(s >> 4) * (1 << k) + chunk]
        total += s & 15
    return FIXED_BITS + 8 * n + total


_CRC_NP = np.array(CRC15_TABLE, np.int64)
_STUFF_NP = [np.array(t, np.int64) for t in _STUFF[1:]]
_STUFF_NP.insert(0, np.zeros(0, np.int64))


def frame_bits_many(frame_ids: np.ndarray, dlcs: np.ndarray, data: np.ndarray) -> np.ndarray:
    """``frame_bits`` of many frames: ids, DLCs (0..8) and data padded to 8 bytes a row (uint8)."""
    dlc = np.asarray(dlcs, np.int64)
    data = np.asarray(data, np.uint8).reshape(len(dlc), 8)
    return frame_bits_packed(frame_ids, dlc, data[np.arange(8) < dlc[:, None]])


def _header_steps() -> tuple[np.ndarray, np.ndarray]:
    """CRC register and stuffing state (new_state * 16 + stuff bits so far) after SOF, identifier,
    RTR, IDE, r0 and DLC, for every ``id << 4 | dlc``: the header depends on nothing else."""
    key = np.arange(0x800 << 4, dtype=np.int64)
    header = (key >> 4) << 7 | (key & 15)
    crc = np.zeros(len(key), np.int64)
    for byte in (header >> 16, (header >> 8) & 0xFF, header & 0xFF):
        crc = ((crc << 8) & 0x7FFF) ^ _CRC_NP[((crc >> 7) ^ byte) & 0xFF]
    s = _STUFF_NP[3][(header >> 16) & 0x3]
    total = s & 15
    for chunk in ((header >> 8) & 0xFF, header & 0xFF):
        s = _STUFF_NP[8][(s >> 4) * 256 + chunk]
        total += s & 15
    return crc, (s >> 4) << 4 | total


_HEADER_CRC, _HEADER_STUFF = _header_steps()


def frame_bits_packed(frame_ids: np.ndarray, dlcs: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """``frame_bits`` of many frames: ids, DLCs (0..8) and their data bytes end to end (uint8
    array or bytes).

    The header's CRC and stuffing come from a table per ``(id, dlc)``; rows are then taken longest
    first, so data byte j is a step over the first ``live[j]`` rows only."""
    ids = np.asarray(frame_ids, np.int64) & 0x7FF
    dlc = np.asarray(dlcs, np.int64)
    packed = (np.frombuffer(packed, np.uint8) if isinstance(packed, (bytes, bytearray, memoryview))
              else np.asarray(packed, np.uint8))
    n = len(ids)
    if len(dlc) != n or (n and not 0 <= dlc.min() <= dlc.max() <= 8) or len(packed) != int(dlc.sum()):
        raise ValueError(f"{n} frame ids, {len(dlc)} DLCs and {len(packed)} data bytes: expected one DLC "
                         "(0..8) per id and as many data bytes as the DLCs add up to")
    order = np.argsort((8 - dlc).astype(np.uint8), kind="stable")      # a radix sort
    live = n - np.cumsum(np.bincount(dlc, minlength=9))        # live[j]: rows with more than j bytes
    first = (np.cumsum(dlc) - dlc)[order]                        # where each row's bytes start
    dlc = dlc[order]
    key = ids[order] << 4 | dlc
    crc = _HEADER_CRC[key]
    s = _HEADER_STUFF[key]                                       # state * 16 + stuff bits so far
    total = s & 15
    for j, m in enumerate(live[:8].tolist()):
        if not m:
            break
        col = packed[first[:m] + j].astype(np.int64)
        c = crc[:m]
        c[:] = ((c << 8) & 0x7FFF) ^ _CRC_NP[((c >> 7) ^ col) & 0xFF]
        sm = s[:m] = _STUFF_NP[8][(s[:m] >> 4) * 256 + col]
        total[:m] += sm & 15
    s = _STUFF_NP[8][(s >> 4) * 256 + (crc >> 7)]
    total += s & 15
    s = _STUFF_NP[7][(s >> 4) * 128 + (crc & 0x7F)]
    total += s & 15
    out = np.empty(n, np.int64)
    out[order] = FIXED_BITS + 8 * dlc + total
    return out
