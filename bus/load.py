"""Bus load in bits with worst-case bit stuffing, against the nominal bit rate.

A classic CAN 2.0A data frame with n data bytes occupies at most

    C(n) = 47 + 8 n + floor((34 + 8 n - 1) / 4)  bits

(47 bits of framing including the 3-bit interframe space, 34 + 8n bits exposed to stuffing, one
stuff bit per 4 in the worst case; Davis, Burns, Bril, Lukkien, "Controller Area Network (CAN)
schedulability analysis: refuted, revisited and revised", Real-Time Systems 35, 2007, eq. 1).
So 8 bytes cost 135 bits, 0 bytes 55 bits.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

NOMINAL_BITRATE = 1_000_000
FRAME_BITS = tuple(47 + 8 * n + (34 + 8 * n - 1) // 4 for n in range(9))


def frame_bits(dlc: int) -> int:
    """Worst-case length in bits of a standard-id data frame with ``dlc`` bytes (0..8)."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"DLC must be 0..8 for a classic CAN frame, got {dlc}")
    return FRAME_BITS[dlc]


class BusLoad:
    """Accumulates worst-case bits, and frames per identifier."""

    def __init__(self, bitrate: int = NOMINAL_BITRATE) -> None:
        self.bitrate = bitrate
        self.bits = 0
        self._count: dict[int, int] = {}      # key frame_id * 16 + dlc

    def add(self, frame_id: int, dlc: int) -> int:
        bits = FRAME_BITS[dlc]
        self.bits += bits
        key = frame_id * 16 + dlc
        count = self._count
        count[key] = count.get(key, 0) + 1
        return bits

    def add_many(self, frame_ids: np.ndarray, dlcs: np.ndarray, bits: np.ndarray) -> None:
        """Account a batch at once: ids, DLCs (0..8) and their ``FRAME_BITS``."""
        self.bits += int(bits.sum())
        keys, counts = np.unique(frame_ids * 16 + dlcs, return_counts=True)
        count = self._count
        for key, n in zip(keys.tolist(), counts.tolist()):
            count[key] = count.get(key, 0) + n

    @property
    def frames(self) -> Counter:
        """Frames per identifier."""
        out: Counter = Counter()
        for key, n in self._count.items():
            out[key >> 4] += n
        return out

    def load_pct(self, duration_s: float) -> float:
        """Share of the bus capacity used over ``duration_s``, in percent."""
        return 100.0 * self.bits / (self.bitrate * duration_s) if duration_s > 0 else 0.0
