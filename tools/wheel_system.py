"""Composes the wheel slice: plant wheels and flight firmware on one python-can bus, plus the
time master and the bus recorder. Only tools/ may import both flightsw/ and plant/.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bus.buslog import REALTIME_BATCH_FRAMES, BusRecorder
from bus.catalogue import Catalogue, default_catalogue
from bus.clock import RealtimeReport, TimeMaster
from bus.host import NodeHost
from bus.nodes import AXES
from bus.transport import model_options, open_bus
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.c import wheel_controller
from flightsw.wheel_test import WheelCommand, WheelTestSequence
from plant.devices.wheel import WheelStandNode, WheelNode
from tools.scenario import Scenario

_run_ids = itertools.count()


@dataclass
class WheelRun:
    """What a run leaves: truth per tick, counters, timing."""
    tick_s: float
    speed_rad_s: dict[str, np.ndarray]
    duty: dict[str, np.ndarray]
    tlm_rpm: dict[str, np.ndarray]
    frames: int = 0
    bus_load_pct: float = 0.0
    rejects: dict[str, dict[str, int]] = field(default_factory=dict)
    wall_s: float = 0.0
    realtime: dict | None = None


class WheelSystem:
    def __init__(self, scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, catalogue: Catalogue | None = None,
                 record_truth: bool = True) -> None:
        self.scn = scn
        cat = catalogue or default_catalogue()
        interface = interface or scn["bus"]["interface"]
        channel = channel or scn["bus"]["channel"]
        if interface in ("lockstep", "virtual"):      # in-process: a private channel per run
            channel = f"{channel}-{next(_run_ids)}"
        self.buses = [open_bus(interface, channel, **model_options(interface, scn["bus"], scn.tick_s))
                      for _ in range(4)]
        master_bus, plant_bus, fsw_bus, log_bus = self.buses
        tick_s = scn.tick_s
        wp = scn.params("wheel")
        self.wheels = {a: WheelNode(cat, a, wp, tick_s) for a in AXES}
        self.stand = WheelStandNode(self.wheels, tick_s)     # the rotors' owner (body held)
        self.driver = WheelDriver(cat, secoc_config=scn.secoc)
        ticks_per_s = round(1.0 / tick_s)
        timeline = [WheelCommand(round(e["t_s"] * ticks_per_s), e["axis"], e["mode"], e["value"])
                    for e in scn.timeline]
        self.controllers = {a: wheel_controller(cat, a, scn["wheel"]["firmware"], scn.secoc) for a in AXES}
        self.plant = NodeHost(plant_bus, cat, [self.stand, *self.wheels.values()], "TICK_DONE_PLANT", "plant",
                              scn.secoc)
        self.fsw = NodeHost(fsw_bus, cat, [WheelTestSequence(self.driver, timeline), self.driver,
                                           *self.controllers.values()], "TICK_DONE_OBC", "flightsw", scn.secoc)
        self.master = TimeMaster(master_bus, cat, ["TICK_DONE_PLANT", "TICK_DONE_OBC"], tick_s)
        self.recorder = BusRecorder(log_bus, tick_s, log_path, bitrate=scn["bus"]["bitrate"])
        self.record_truth = record_truth
        n = scn.n_ticks
        self.run_data = WheelRun(tick_s, {a: np.zeros(n) for a in AXES}, {a: np.zeros(n) for a in AXES},
                                 {a: np.zeros(n) for a in AXES})

    def _pump(self) -> int:
        return self.plant.poll() + self.fsw.poll() + self.recorder.poll()

    def _sample(self, tick: int) -> None:
        d = self.run_data
        for a in AXES:
            d.speed_rad_s[a][tick] = self.wheels[a].speed_rad_s
            d.duty[a][tick] = self.wheels[a].motor.duty
            d.tlm_rpm[a][tick] = self.driver.telemetry[a].speed_rpm

    def run(self, n_ticks: int | None = None, realtime: bool = False, speed: float = 1.0,
            progress=None, busy_wait: bool = False) -> WheelRun:
        n = self.scn.n_ticks if n_ticks is None else n_ticks
        sample = self._sample if self.record_truth else None

        def on_tick(tick: int) -> None:
            if sample is not None:
                sample(tick)
            if progress is not None and tick % 2000 == 0:
                progress(tick, n)

        if realtime:
            self.recorder.batch_frames = REALTIME_BATCH_FRAMES
        start = time.perf_counter()
        try:
            if realtime:
                report: RealtimeReport = self.master.run_realtime(0, n, speed, self._pump, on_tick, busy_wait)
                self.run_data.realtime = report.summary()
            else:
                self.master.run_lockstep(0, n, self._pump, on_tick)
            self._pump()
        finally:
            self.run_data.wall_s = time.perf_counter() - start
            self.close()
        d = self.run_data
        d.frames = self.recorder.frames
        arbiter = getattr(self.buses[0], "arbiter", None)     # the arbitration model's load, when modelled
        d.bus_load_pct = (arbiter.summary()["bus_load_pct"] if arbiter is not None
                          else self.recorder.load.load_pct(n * self.scn.tick_s))
        d.rejects = {"plant": dict(self.plant.rejects), "flightsw": dict(self.fsw.rejects),
                     "time_master": dict(self.master.rejects)}
        return d

    def close(self) -> None:
        self.recorder.close()
        for bus in self.buses:
            bus.shutdown()
