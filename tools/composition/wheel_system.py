"""Composes the wheel slice: plant wheels and flight firmware on one python-can bus, plus the
time master and the bus recorder. Only tools/ may import both flightsw/ and plant/.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bus.catalogue import Catalogue, default_catalogue
from bus.contract import TICK_S, TICKS_PER_S
from bus.nodes import AXES
from bus.transport import model_options
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel_command_timeline import WheelCommand, WheelCommandTimeline
from plant.devices.wheel import WheelStandNode, WheelNode
from tools.composition.engine import engine_kind
from tools.composition.system import Composition
from tools.composition.wheel_firmware import wheel_controllers
from tools.scenario import Scenario

_run_ids = itertools.count()


@dataclass
class WheelRun:
    """What a run leaves: truth per tick (bus/contract.py's TICK_S), counters, timing."""
    speed_rad_s: dict[str, np.ndarray]
    duty: dict[str, np.ndarray]
    tlm_rpm: dict[str, np.ndarray]
    frames: int = 0
    bus_load_pct: float = 0.0
    rejects: dict[str, dict[str, int]] = field(default_factory=dict)
    wall_s: float = 0.0
    realtime: dict | None = None

    @classmethod
    def zeros(cls, n: int) -> "WheelRun":
        """``n`` ticks of zeros per axis, to be filled by the run."""
        return cls({a: np.zeros(n) for a in AXES}, {a: np.zeros(n) for a in AXES}, {a: np.zeros(n) for a in AXES})


class WheelSystem(Composition):
    """The wheel slice on named buses (tools/composition/system.py): the plant host (wheels on a stand)
    and the flight host (test sequence, OBC wheel driver, wheel controllers)."""

    engine_name = "python"          # what carries the 5 ms path (tools/composition/wheel_engine.py: "c")

    def __init__(self, scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, catalogue: Catalogue | None = None,
                 record_truth: bool = True) -> None:
        self.scn = scn
        engine_kind(scn)        # [engine] kind resolved (a note, or ValueError for a "c" that cannot build)
        cat = catalogue or default_catalogue()
        interface = interface or scn["bus"]["interface"]
        channel = log_channel = channel or scn["bus"]["channel"]
        if interface in ("lockstep", "virtual"):      # in-process: a private channel per run
            channel = f"{channel}-{next(_run_ids)}"
        super().__init__(cat, interface, channel, ["master", "plant", "flightsw", "recorder"],
                         model_options(interface, scn["bus"]), log_channel)
        wp = scn.params("wheel")
        self.wheels = {a: WheelNode(cat, a, wp) for a in AXES}
        self.stand = WheelStandNode(self.wheels)     # the rotors' owner (body held)
        self.driver = WheelDriver(cat, secoc_config=scn.secoc)
        timeline = [WheelCommand(round(e["t_s"] * TICKS_PER_S), e["axis"], e["mode"], e["value"])
                    for e in scn.timeline]
        try:
            self.controllers = dict(zip(AXES, wheel_controllers(cat, scn)))
        except BaseException:               # a board that did not start: the buses opened above close
            for bus in self.buses.values():
                bus.shutdown()
            raise
        hosts = {"plant": ([self.stand, *self.wheels.values()], "TICK_DONE_PLANT"),
                 "flightsw": ([WheelCommandTimeline(self.driver, timeline), self.driver, *self.controllers.values()],
                              "TICK_DONE_OBC")}
        self.compose(hosts, scn["bus"]["bitrate"], log_path, secoc_config=scn.secoc)
        self.plant, self.fsw = self.hosts["plant"], self.hosts["flightsw"]
        self.record_truth = record_truth
        self.run_data = WheelRun.zeros(scn.n_ticks)

    def _sample(self, tick: int) -> None:
        d = self.run_data
        for a in AXES:
            d.speed_rad_s[a][tick] = self.wheels[a].speed_rad_s
            d.duty[a][tick] = self.wheels[a].motor.duty
            d.tlm_rpm[a][tick] = self.driver.telemetry[a].speed_rpm

    def run(self, n_ticks: int | None = None, realtime: bool = False, speed: float = 1.0,
            progress=None, busy_wait: bool = False) -> WheelRun:
        n = self.scn.n_ticks if n_ticks is None else n_ticks
        try:
            super().run(n, self._sample if self.record_truth else None, progress, realtime, speed, busy_wait)
        finally:
            self.run_data.wall_s = self.wall_s
        d = self.run_data
        d.realtime = self.realtime
        d.frames = self.recorder.frames
        model = self.bus_model()        # the arbitration model's load, when the bus models it
        d.bus_load_pct = model["bus_load_pct"] if model is not None else self.recorder.load.load_pct(n * TICK_S)
        d.rejects = self.rejects()
        return d
