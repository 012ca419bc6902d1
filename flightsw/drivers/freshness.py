"""What every OBC sensor driver answers the same way: how fresh its data is.

A driver sets ``tick`` on SYNC, ``last_frame_tick`` when any frame of its device arrives,
``latest_valid`` for the newest frame and ``sample`` (with ``sample_tick``) for the newest valid one,
and passes each valid sample's raw measurement fields to ``note_sample``: ``repeats`` counts the
valid samples in a row identical to the one before. A live sensor's noise (hundreds of LSB on the
magnetometer, several on the sun sensors and star centroids) makes even two in a row rare, so a run
of them is a frozen output (FDIR: ``FROZEN_SAMPLES``).

``keep`` stores a new valid sample: the newest as ``sample``, and the newest ``RECENT_SAMPLES`` for
``samples_since`` (the estimator fuses every sample of a cycle at its own time, not just the last).
"""
from __future__ import annotations

from collections import deque

RECENT_SAMPLES = 32          # more than one 1 s estimator cycle of the fastest (10 Hz) sensor


class Freshness:
    tick: int
    last_frame_tick: int
    stale_ticks: int
    latest_valid: bool
    sample: object
    repeats: int = 0
    _last_key: tuple | None = None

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
