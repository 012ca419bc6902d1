"""What every OBC sensor driver answers the same way: how fresh its data is.

A driver sets ``tick`` on SYNC, ``last_frame_tick`` when any frame of its device arrives,
``latest_valid`` for the newest frame and ``sample`` (with ``sample_tick``) for the newest valid one,
and passes each valid sample's raw measurement fields to ``note_sample``: ``repeats`` counts the
valid samples in a row identical to the one before. A live sensor's noise (hundreds of LSB on the
magnetometer, several on the sun sensors and star centroids) makes even two in a row rare, so a run
of them is a frozen output (FDIR: ``FROZEN_SAMPLES``).
"""
from __future__ import annotations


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
