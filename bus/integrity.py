"""End-to-end protection: CRC-8 and alive counters (AUTOSAR E2E profile 1 style).

CRC-8 SAE J1850 as AUTOSAR specifies it (Specification of CRC Routines, "CRC8"):
polynomial 0x1D, initial value 0xFF, final XOR 0xFF, no reflection; check value of the ASCII
string "123456789" is 0x4B. Like E2E profile 1, the frame's data id (here the 11-bit CAN id,
two bytes little endian) is fed in before the payload, so a frame that arrives under the wrong
id fails its CRC.

Time frames (SYNC, TICK_DONE: the counter is the 32-bit tick itself) must carry the next tick;
any other tick (a lost frame's successor, a stale, replayed or forged one) is rejected and held as
a candidate. A candidate sequence re-synchronises the receiver only after ``RESYNC_FRAMES`` frames in
a row that follow each other with no frame of the current sequence between them (the current
sequence going on clears the candidate): a time master that restarted at another tick, whose old
sequence has stopped, is followed after that many (``bus/clock.py`` ``TimeMaster.restart_at``
sends them first), while forged frames between the genuine master's SYNCs never move the clock:
it takes ``RESYNC_FRAMES`` forged frames in a row within one tick (with ``[bus] secoc = true`` no
number does: bus/secoc.py authenticates SYNC). Before, two in a row re-synchronised, so two forged
SYNCs (k+1000, k+1001) moved every host 1000 ticks ahead and the run ended waiting for TICK_DONE.
Application frames follow the two-in-a-row rule with their alive counters (bus/receiver.py
``counter_skipped``): a replayed old frame is dropped and counted once, and the genuine stream goes
on being accepted.
"""
from __future__ import annotations

CRC8_POLY = 0x1D
CRC8_INIT = 0xFF
CRC8_XOR_OUT = 0xFF
RESYNC_FRAMES = 16      # time frames in a row that re-synchronise a receiver (more than a forger's burst of 10)
TICK_MASK = 0xFFFFFFFF  # the 32-bit tick


def _make_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


CRC8_TABLE = _make_table(CRC8_POLY)


def crc8(data: bytes | bytearray, init: int = CRC8_INIT) -> int:
    """CRC-8 SAE J1850 of ``data`` (AUTOSAR Crc_CalculateCRC8)."""
    table = CRC8_TABLE
    crc = init
    for b in data:
        crc = table[crc ^ b]
    return crc ^ CRC8_XOR_OUT


def crc_seed(can_id: int) -> int:
    """The CRC register after the data id (the CAN id, 2 bytes little endian)."""
    return CRC8_TABLE[CRC8_TABLE[CRC8_INIT ^ (can_id & 0xFF)] ^ (can_id >> 8)]


def frame_crc(can_id: int, payload: bytes | bytearray) -> int:
    """CRC of a frame: data id (CAN id, 2 bytes LE) then the payload bytes before the CRC byte."""
    table = CRC8_TABLE
    crc = crc_seed(can_id)
    for b in payload:
        crc = table[crc ^ b]
    return crc ^ CRC8_XOR_OUT


def follows_candidate(pending: dict, frame_id: int, tick: int) -> bool:
    """A time frame that is not the next tick: held in ``pending`` (frame id -> (tick, run length))
    as the candidate sequence's newest frame; True once it makes ``RESYNC_FRAMES`` in a row (the
    receiver then follows it)."""
    candidate = pending.get(frame_id)
    run = candidate[1] + 1 if candidate is not None and (tick - candidate[0]) & TICK_MASK == 1 else 1
    if run >= RESYNC_FRAMES:
        del pending[frame_id]
        return True
    pending[frame_id] = (tick, run)
    return False
