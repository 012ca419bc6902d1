"""The base of the OBC drivers of one-frame sampled sensors: magnetometer, CSS and FSS.

The flight-side counterpart of plant/devices/sampled_sensor.py. Each of these sensors sends one data
frame, ``FRAME``, with its measurement fields and a VALID flag. ``start_sampled`` (in the constructor)
starts the freshness state (flightsw/drivers/freshness.py) and reads the fields' DBC scales once,
checking their unit where the driver needs one; ``subscriptions`` hands the frame to the driver's
``_on_frame``, which takes ``measured(fields)`` (the raw fields and raw * scale, the physical values)
and stores a valid sample with ``accept`` (flightsw/drivers/freshness.py).
"""
from __future__ import annotations

from typing import Callable

from bus.catalogue import Catalogue
from flightsw.drivers.freshness import Freshness


class SampledSensorDriver(Freshness):
    FRAME: str

    def start_sampled(self, catalogue: Catalogue, stale_ticks: int, fields: tuple[str, ...],
                      unit: str | None = None) -> None:
        """Freshness from ``stale_ticks``; getters and scales of ``fields`` (ValueError unless each is
        in ``unit``, when given) and of VALID in ``FRAME``."""
        self.start_freshness(stale_ticks)
        spec = catalogue[self.FRAME]
        sig = {s.name: s for s in spec.signals}
        if unit is not None and any(sig[n].unit != unit for n in fields):
            raise ValueError(f"{self.FRAME}: {', '.join(fields)} must be in {unit} in the DBC")
        self._measured = spec.getter(*fields)
        self._valid_field = spec.getter("VALID")
        self._scale = tuple(sig[n].scale for n in fields)

    def subscriptions(self) -> dict[str, Callable[[tuple], None]]:
        return {self.FRAME: self._on_frame}

    def _on_frame(self, fields: tuple) -> None:
        raise NotImplementedError

    def flagged_valid(self, fields: tuple) -> bool:
        """The frame's VALID flag is 1."""
        return self._valid_field(fields) == 1

    def measured(self, fields: tuple) -> tuple[tuple, list[float]]:
        """(raw measurement fields, their physical values raw * DBC scale)."""
        raw = self._measured(fields)
        return raw, [r * s for r, s in zip(raw, self._scale)]
