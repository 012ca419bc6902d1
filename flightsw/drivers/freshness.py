"""What every OBC sensor driver answers the same way: how fresh its data is.

``start_freshness(stale_ticks)`` (in the constructor) checks ``stale_ticks`` and sets the state below
to "nothing yet"; ``frame_arrived()`` starts every frame handler: it counts the frame, stamps
``last_frame_tick`` and returns the arrival tick, ``tick + 1`` (bus/host.py: a frame sent on SYNC k
reaches the OBC after it ran tick k, so the flight software first uses it at k + 1).

A driver sets ``tick`` on SYNC, ``last_frame_tick`` when any frame of its device arrives,
``latest_valid`` for the newest frame and ``sample`` (with ``sample_tick``) for the newest valid one,
and passes each valid sample's raw measurement fields to ``note_sample``: ``repeats`` counts the
valid samples in a row identical to the one before. A live sensor's noise (hundreds of LSB on the
magnetometer, several on the sun sensors and star centroids) makes even two in a row rare, so a run
of them is a frozen output (FDIR: ``FROZEN_SAMPLES``).

``keep`` stores a new valid sample: the newest as ``sample``, and the newest ``RECENT_SAMPLES`` for
``samples_since`` (the estimator fuses every sample of a cycle at its own time, not just the last).
``accept`` is what a driver calls with a new valid sample: ``note_sample``, ``keep`` and its arrival
tick as ``last_tick``.
"""
from __future__ import annotations

from collections import deque

import numpy as np

RECENT_SAMPLES = 32          # more than one 1 s estimator cycle of the fastest (10 Hz) sensor


class Freshness:
    tick: int
    last_frame_tick: int
    stale_ticks: int
    latest_valid: bool
    sample: object
    repeats: int = 0
    _last_key: tuple | None = None

    def start_freshness(self, stale_ticks: int) -> None:
        """The state every sensor driver starts with; ValueError unless ``stale_ticks`` is an integer >= 1."""
        if isinstance(stale_ticks, bool) or not isinstance(stale_ticks, (int, np.integer)) or stale_ticks < 1:
            raise ValueError(f"stale_ticks: {stale_ticks!r} must be an integer >= 1")
        self.stale_ticks = int(stale_ticks)
        self.tick = -1
        self.sample = None                 # latest valid sample
        self.latest_valid = False          # was the newest frame a valid sample?
        self.last_tick = -1                # arrival tick of the latest valid sample
        self.last_frame_tick = -1          # arrival tick of the latest frame of any kind
        self.frames = 0

    def frame_arrived(self) -> int:
        """The start of a frame handler: the frame counted and stamped; returns its arrival tick."""
        arrival = self.tick + 1
        self.frames += 1
        self.last_frame_tick = arrival
        return arrival

    def note_sample(self, key: tuple) -> None:
        """A valid sample's raw measurement fields (for the frozen-output count)."""
        self.repeats = self.repeats + 1 if key == self._last_key else 0
        self._last_key = key

    def keep(self, sample) -> None:
        """A new valid sample (it has a ``sample_tick``)."""
        self.sample = sample
        recent = self.__dict__.get("_recent")
        if recent is None:
            recent = self._recent = deque(maxlen=RECENT_SAMPLES)
        recent.append(sample)

    def accept(self, raw: tuple, sample, arrival: int) -> None:
        """A new valid sample, arrived at tick ``arrival``: ``note_sample(raw)``, ``keep(sample)`` and
        ``last_tick``."""
        self.note_sample(raw)
        self.keep(sample)
        self.last_tick = arrival

    def samples_since(self, tick: int) -> list:
        """The kept valid samples taken after ``tick``, oldest first."""
        return [s for s in self.__dict__.get("_recent", ()) if s.sample_tick > tick]

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick

    def stale(self, tick: int | None = None) -> bool:
        """No frame from the device (valid or not) for more than ``stale_ticks``, or none ever."""
        now = self.tick if tick is None else tick
        return self.last_frame_tick < 0 or now - self.last_frame_tick > self.stale_ticks

    @property
    def valid(self) -> bool:
        """The newest frame was a valid sample and the device is not stale."""
        return self.latest_valid and not self.stale()

    def age_ticks(self, tick: int | None = None) -> int | None:
        """Ticks since the newest valid sample was taken (None without one)."""
        now = self.tick if tick is None else tick
        return None if self.sample is None else now - self.sample.sample_tick
