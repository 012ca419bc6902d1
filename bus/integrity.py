"""End-to-end protection: CRC-8 and alive counters (AUTOSAR E2E profile 1 style).

CRC-8 SAE J1850 as AUTOSAR specifies it (Specification of CRC Routines, "CRC8"):
polynomial 0x1D, initial value 0xFF, final XOR 0xFF, no reflection; check value of the ASCII
string "123456789" is 0x4B. Like E2E profile 1, the frame's data id (here the 11-bit CAN id,
two bytes little endian) is fed in before the payload, so a frame that arrives under the wrong
id fails its CRC.

Time frames (SYNC, TICK_DONE: the counter is the 32-bit tick itself) must carry the next tick;
any other tick (a lost frame's successor, a stale, replayed or forged one) is rejected, unless it
is the successor of the previous rejected one: two in a row that follow each other re-synchronise
(a time master that restarted, a receiver that missed a stretch). So one bad frame never moves a
clock, and a lost SYNC costs its receiver one more tick. Application frames follow the same rule
with their alive counters (bus/receiver.py ``counter_skipped``): a replayed old frame is dropped
and counted once, and the genuine stream goes on being accepted.
"""
from __future__ import annotations

CRC8_POLY = 0x1D
CRC8_INIT = 0xFF
CRC8_XOR_OUT = 0xFF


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
