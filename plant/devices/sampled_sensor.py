"""The shape every sampled sensor node of the plant shares: checked arguments, data frames on the
SYNC ticks of its schedule, a heartbeat each ``heartbeat_ticks`` (bus/contract.py).

A subclass names its node (``name``, whose heartbeat is ``HB_<name>``), its data frames and the
payload it sends in each, in the frames' DBC order (``data_frames``, one or more frames of one
layout, and ``payload``, checked at construction), its parameter class (``params_cls``), and
implements ``measure()``: one sample, one raw payload per data frame, drawn from its own ``rng``.
On SYNC k the node sends the sample's frames, in ``data_frames`` order, when
``k % period_ticks == phase_ticks``, then its heartbeat when ``k % heartbeat_ticks == 0``. It
subscribes to nothing. MAG, CSS and FSS send one frame a sample; the star tracker three
(STR_STAR1..3, one star each).
"""
from __future__ import annotations

import numpy as np

from bus.catalogue import Catalogue, FrameSpec
from bus.contract import HB_OPERATIONAL, HEARTBEAT_TICKS
from bus.transmitter import Transmitter, heartbeat_transmitter
from plant.devices.checks import check_node


class SampledSensorNode:
    """Base of MagnetometerNode, CssNode, FssNode, StarTrackerNode."""

    name: str
    data_frames: tuple[str, ...]
    payload: tuple[str, ...]
    params_cls: type

    def __init__(self, catalogue: Catalogue, params, truth, rng: np.random.Generator,
                 period_ticks: int, phase_ticks: int = 0, heartbeat_ticks: int = HEARTBEAT_TICKS) -> None:
        check_node(params, self.params_cls, rng, period_ticks, phase_ticks, heartbeat_ticks)
        specs = [catalogue[n] for n in self.data_frames]
        for spec in specs:
            spec.expect_payload(*self.payload)
            self.check_frame(spec)
        self.params = params
        self.truth = truth
        self.rng = rng
        self._period, self._phase, self._hb_ticks = int(period_ticks), int(phase_ticks), int(heartbeat_ticks)
        self._data = tuple(Transmitter(spec) for spec in specs)
        self._hb = heartbeat_transmitter(catalogue[f"HB_{self.name}"])
        self.samples = 0

    def check_frame(self, spec: FrameSpec) -> None:
        """ValueError if a data frame of the DBC is not what ``measure`` encodes for (scale, range)."""

    def measure(self) -> tuple[tuple[int, ...], ...]:
        """One sample: a raw payload, in ``payload`` order, for each of ``data_frames``."""
        raise NotImplementedError

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        if tick % self._period == self._phase:
            for tx, fields in zip(self._data, self.measure()):
                send(tx.frame(*fields))
            self.samples += 1
        if tick % self._hb_ticks == 0:
            send(self._hb.frame(HB_OPERATIONAL))
