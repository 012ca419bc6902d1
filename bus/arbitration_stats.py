"""What the arbitration model's ended ticks carried (bus/arbitration.py's figures), per identifier.

Per 11-bit identifier: frames delivered, frames delayed into a later tick, frames dropped at a full
transmit backlog, the worst latency in bits (from the SYNC the frame was queued after to the end of
its last bit: ``waited ticks * bits_per_tick + bits into its tick``) and the most ticks waited; for
the bus, the bits carried and the ticks that delayed a frame. :meth:`ArbitrationStats.summary`:
load = bits / (bitrate * ticks * TICK_S) (bus/contract.py's tick), latencies in us at ``bitrate``.
"""
from __future__ import annotations

import numpy as np

from bus.contract import TICK_S

N_IDS = 0x800                  # 11-bit identifiers


class ArbitrationStats:
    """The figures of one channel's model at ``bitrate`` bit/s, ``budget`` bits a tick."""

    def __init__(self, bitrate: int, budget: int) -> None:
        self.bitrate, self.budget = bitrate, budget
        self.bits = 0                       # actual bits carried by ended ticks
        self.overflow_ticks = 0             # ticks that delayed a frame
        self.frames = np.zeros(N_IDS, np.int64)
        self.delayed = np.zeros(N_IDS, np.int64)
        self.dropped = np.zeros(N_IDS, np.int64)
        self.latency_max_bits = np.zeros(N_IDS, np.int64)
        self.delay_max_ticks = np.zeros(N_IDS, np.int64)

    def record(self, frame_id: int, waited: int, end_bits: int) -> None:
        """A frame delivered ``waited`` ticks after the one it was queued in, ending ``end_bits`` into its tick."""
        fid = frame_id & 0x7FF
        self.frames[fid] += 1
        latency = waited * self.budget + end_bits
        if latency > self.latency_max_bits[fid]:
            self.latency_max_bits[fid] = latency
        if waited:
            self.delayed[fid] += 1
            if waited > self.delay_max_ticks[fid]:
                self.delay_max_ticks[fid] = waited

    def record_bulk(self, ids: np.ndarray, bits: np.ndarray, end_bits: np.ndarray) -> None:
        """Frames (masked ids, their bits, each one's end in its tick) delivered in the tick they were queued in."""
        self.bits += int(bits.sum())
        self.frames += np.bincount(ids, minlength=N_IDS)
        np.maximum.at(self.latency_max_bits, ids, end_bits)

    def summary(self, ticks: int, waiting: int) -> dict:
        """Load and per-identifier figures after ``ticks`` ended ticks, ``waiting`` frames held (JSON-ready)."""
        duration = ticks * TICK_S
        us = 1e6 / self.bitrate
        per_id = {}
        for fid in np.flatnonzero(self.frames | self.dropped).tolist():
            per_id[f"0x{fid:03X}"] = {
                "frames": int(self.frames[fid]), "delayed": int(self.delayed[fid]),
                "dropped": int(self.dropped[fid]),
                "latency_us_max": round(float(self.latency_max_bits[fid]) * us, 1),
                "delay_ticks_max": int(self.delay_max_ticks[fid])}
        return {"bitrate": self.bitrate, "tick_s": TICK_S, "ticks": ticks,
                "bits_per_tick": self.budget, "bits": self.bits,
                "bus_load_pct": round(100.0 * self.bits / (self.bitrate * duration), 3) if duration else 0.0,
                "overflow_ticks": self.overflow_ticks,
                "frames_delayed": int(self.delayed.sum()), "frames_dropped": int(self.dropped.sum()),
                "waiting": waiting, "per_id": per_id}
