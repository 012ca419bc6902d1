"""Records chosen frames as they cross the bus, decoded to engineering values, for CSV and plots.

A listener on its own bus connection (with an acceptance filter where the bus supports one): it
sees exactly what a receiver on the bus would, validated by a Receiver, stamped with the time of
the SYNC that opened the tick.
"""
from __future__ import annotations

import csv
from pathlib import Path

import can
import numpy as np

from bus.catalogue import Catalogue
from bus.contract import TICK_S
from bus.lockstep_bus import LockstepBus
from bus.nodes import SYNC_ID
from bus.receiver import Receiver


class FrameLog:
    def __init__(self, bus: can.BusABC, catalogue: Catalogue, frame_names: list[str]) -> None:
        self.bus = bus
        self.specs = {catalogue[n].frame_id: catalogue[n] for n in frame_names}
        self.rows: dict[str, list[tuple]] = {n: [] for n in frame_names}
        self.receiver = Receiver(catalogue)
        self._t = 0.0
        if isinstance(bus, LockstepBus):
            bus.set_filters([{"can_id": i, "can_mask": 0x7FF} for i in (SYNC_ID, *self.specs)])

    def poll(self) -> int:
        n = 0
        while (msg := self.bus.recv(0)) is not None:
            n += 1
            frame_id = msg.arbitration_id
            if frame_id == SYNC_ID and len(msg.data) >= 4:
                self._t = int.from_bytes(msg.data[:4], "little") * TICK_S
            elif frame_id in self.specs:
                fields = self.receiver.accept(msg, self.specs[frame_id])
                if fields is not None:
                    self.rows[self.specs[frame_id].name].append((self._t, *fields))
        return n

    def array(self, name: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times and each signal of frame ``name`` in engineering units (DBC scale and offset)."""
        spec = next(s for s in self.specs.values() if s.name == name)
        rows = np.array(self.rows[name], dtype=float).reshape(-1, 1 + len(spec.signals))
        return rows[:, 0], {s.name: rows[:, 1 + i] * s.scale + s.offset for i, s in enumerate(spec.signals)}

    def write_csv(self, path: Path, name: str) -> None:
        t, signals = self.array(name)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", *(f"{k}_{self._unit(name, k)}" if self._unit(name, k) else k for k in signals)])
            for i in range(len(t)):
                w.writerow([f"{t[i]:.3f}", *(f"{v[i]:.6g}" for v in signals.values())])

    def _unit(self, name: str, signal: str) -> str:
        spec = next(s for s in self.specs.values() if s.name == name)
        return next(s.unit for s in spec.signals if s.name == signal)
