"""candump -L text for a batch of frames at once, vectorised (numpy).

One line per frame, exactly as python-can's ``CanutilsLogWriter`` writes a received classic
data frame with an 11-bit id:

    (SECONDS.MICROSECONDS) CHANNEL III#DDDDDDDDDDDDDDDD R

Each column of the batch is written for every frame at once into a fixed-width byte table; the
characters a line does not use (leading zeros of the seconds, data bytes past the DLC) are masked
out, so the table read row by row is the text. Frames this does not cover (extended, remote,
error, FD or transmitted frames, DLC not the data length) are the caller's to format
(``bus/buslog.py`` hands such a batch to python-can's writer).
"""
from __future__ import annotations

import numpy as np

_HEX = np.frombuffer(b"0123456789ABCDEF", np.uint8)
_DIGITS = _HEX[:10]


def lines(t_us: np.ndarray, ids: np.ndarray, dlc: np.ndarray, data: np.ndarray,
          channel: str = "can0") -> bytes:
    """candump lines of ``n`` frames: timestamps in integer microseconds (n,), 11-bit ids (n,),
    DLC 0..8 (n,), payload bytes padded to 8 (n, 8) uint8. Returns ASCII text."""
    n = len(ids)
    if n == 0:
        return b""
    sec = t_us // 1_000_000
    usec = t_us - sec * 1_000_000
    nd = max(1, len(str(int(sec.max()))))
    chan = np.frombuffer(f") {channel} ".encode("ascii"), np.uint8)
    width = 1 + nd + 1 + 6 + len(chan) + 3 + 1 + 16 + 3
    buf = np.empty((n, width), np.uint8)
    keep = np.ones((n, width), bool)
    buf[:, 0] = ord("(")
    col = 1
    for k in range(nd):                                     # seconds, leading zeros dropped
        p = 10 ** (nd - 1 - k)
        buf[:, col] = _DIGITS[(sec // p) % 10]
        if p > 1:
            keep[:, col] = sec >= p
        col += 1
    buf[:, col] = ord(".")
    col += 1
    for k in range(6):                                      # microseconds, always 6 digits
        buf[:, col] = _DIGITS[(usec // 10 ** (5 - k)) % 10]
        col += 1
    buf[:, col:col + len(chan)] = chan
    col += len(chan)
    for shift in (8, 4, 0):                                 # the id, 3 hex digits
        buf[:, col] = _HEX[(ids >> shift) & 0xF]
        col += 1
    buf[:, col] = ord("#")
    col += 1
    hexdata = buf[:, col:col + 16]
    hexdata[:, 0::2] = _HEX[data >> 4]
    hexdata[:, 1::2] = _HEX[data & 0xF]
    keep[:, col:col + 16] = np.arange(16) < (2 * dlc)[:, None]
    col += 16
    buf[:, col:col + 3] = np.frombuffer(b" R\n", np.uint8)
    return buf[keep].tobytes()
