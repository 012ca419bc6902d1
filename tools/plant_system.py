"""Composes the plant: spacecraft dynamics, world, wheels, torquers and sensors as CAN nodes on
one host, with the time master and the bus recorder; optionally the flight nodes on another host.
"""
from __future__ import annotations

import importlib
import itertools
import time
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from bus.buslog import REALTIME_BATCH_FRAMES, BusRecorder
from bus.catalogue import Catalogue, default_catalogue
from bus.clock import TimeMaster
from bus.host import Node, NodeHost
from bus.nodes import AXES, CSS, FSS, MAG, STR
from bus.transport import model_options, open_bus, wait_readable
from plant.devices.sensor_fault import FaultySensor, SensorFaultParams
from plant.devices.torquer import TorquerNode
from plant.devices.wheel import WheelNode
from plant.spacecraft import SpacecraftNode
from plant.truth import Truth
from plant.world.environment import World
from tools.frame_log import FrameLog
from tools.scenario import Scenario

SENSORS = (  # section, module, node class, node id (seeds the device's own generator), data frames
    ("magnetometer", "plant.devices.magnetometer", "MagnetometerNode", MAG, ("MAG_DATA",)),
    ("css", "plant.devices.css", "CssNode", CSS, ("CSS_DATA",)),
    ("fss", "plant.devices.fss", "FssNode", FSS, ("FSS_DATA",)),
    ("star_tracker", "plant.devices.star_tracker", "StarTrackerNode", STR, ("STR_STAR1", "STR_STAR2", "STR_STAR3")),
)
SENSOR_FRAMES = {section: list(frames) for section, *_, frames in SENSORS}
_run_ids = itertools.count()
SETTLE_QUIET_S = 0.1        # after the last tick: the bus is quiet this long when other processes are done


def make_world(scn: Scenario) -> World:
    w = {k: v for k, v in scn["world"].items() if v not in (None, "")}
    try:
        return World(**w)
    except ValueError as exc:
        raise ValueError(f"{scn.path.name} [world]: {exc}") from None


class PlantSystem:
    """The plant host (and, if given, flight nodes) on a bus, run by a lockstep time master."""

    def __init__(self, scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, flight_nodes: Iterable[Node] | None = None,
                 catalogue: Catalogue | None = None, frame_log: list[str] | None = None,
                 bus_options: dict | None = None, remote_participants: Iterable[str] = ()) -> None:
        """``bus_options``: extra python-can arguments (socketcand: host, port). ``remote_participants``:
        TICK_DONE frames of hosts in other processes (``TICK_DONE_OBC`` for `adcs plant`)."""
        self.scn = scn
        bus_options = dict(bus_options or {})
        cat = self.catalogue = catalogue or default_catalogue()
        interface = interface or scn["bus"]["interface"]
        channel = channel or scn["bus"]["channel"]
        if interface in ("lockstep", "virtual"):
            channel = f"{channel}-plant-{next(_run_ids)}"
        flight_nodes = list(flight_nodes or [])
        bus_options.update(model_options(interface, scn["bus"], scn.tick_s))
        self.buses = [open_bus(interface, channel, **bus_options) for _ in range(3)]
        if flight_nodes:
            self.buses.append(open_bus(interface, channel, **bus_options))
        self.frame_log = None
        if frame_log:
            self.buses.append(open_bus(interface, channel, **bus_options))
            self.frame_log = FrameLog(self.buses[-1], cat, frame_log, scn.tick_s)
        tick_s = scn.tick_s
        seed = scn["scenario"]["seed"]
        self.world = make_world(scn)
        self.world.precompute(scn.n_ticks * tick_s)
        self.truth = Truth()
        self.wheels = {a: WheelNode(cat, a, scn.params("wheel"), tick_s) for a in AXES}
        self.torquer = TorquerNode(cat, scn.params("torquer"), tick_s)
        self.spacecraft = SpacecraftNode(scn.params("spacecraft"), self.world, self.wheels, self.torquer,
                                         self.truth, tick_s, scn.params("wheel_disturbances"))
        step_ticks = self.spacecraft.step_ticks
        self.sensors: dict[str, Node] = {}
        for section, module, cls, node_id, frames in SENSORS:
            if section not in scn.sections or not scn[section]["enabled"]:
                continue
            period = round(1.0 / (scn[section]["rate_hz"] * tick_s))
            if period % step_ticks:
                raise ValueError(f"[{section}].rate_hz {scn[section]['rate_hz']}: the sample period must be a "
                                 f"whole number of dynamics steps ({scn.params('spacecraft').step_s} s)")
            node_cls = getattr(importlib.import_module(module), cls)
            node = node_cls(cat, scn.params(section), self.truth, np.random.default_rng([seed, node_id]), period)
            if scn[section]["fault"] != "none":          # the device fails (plant/devices/sensor_fault.py)
                node = FaultySensor(node, cat, list(frames),
                                    SensorFaultParams(scn[section]["fault"], scn[section]["fault_at_s"]), tick_s)
            self.sensors[section] = node
        plant_nodes = [self.torquer, self.spacecraft, *self.wheels.values(), *self.sensors.values()]
        self.plant = NodeHost(self.buses[1], cat, plant_nodes, "TICK_DONE_PLANT", "plant", scn.secoc)
        self.hosts = [self.plant]
        participants = ["TICK_DONE_PLANT"]
        if flight_nodes:
            self.fsw = NodeHost(self.buses[3], cat, flight_nodes, "TICK_DONE_OBC", "flightsw", scn.secoc)
            self.hosts.append(self.fsw)
            participants.append("TICK_DONE_OBC")
        self.remote_participants = list(remote_participants)
        participants += self.remote_participants
        self.master = TimeMaster(self.buses[0], cat, participants, tick_s)
        self.recorder = BusRecorder(self.buses[2], tick_s, log_path, bitrate=scn["bus"]["bitrate"])
        self.listeners: list[Callable] = []
        self.wall_s = 0.0
        self.realtime: dict | None = None      # RealtimeReport.summary() of a real-time run

    def pump(self) -> int:
        n = 0
        for host in self.hosts:
            n += host.poll()
        if self.frame_log is not None:
            self.frame_log.poll()
        return n + self.recorder.poll()

    def wait(self, max_s: float) -> None:
        """Block until one of this process's buses has input (participants in other processes)."""
        wait_readable(self.buses, max_s)

    def settle(self, quiet_s: float = SETTLE_QUIET_S) -> None:
        """Record what other processes still send after the last tick, until the bus is quiet."""
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            if self.pump() + self.master.collect(0.0):
                deadline = time.monotonic() + quiet_s
            else:
                self.wait(quiet_s)

    def run(self, n_ticks: int | None = None, on_tick: Callable[[int], None] | None = None,
            progress=None, realtime: bool = False, speed: float = 1.0, busy_wait: bool = False) -> None:
        """Lockstep (default) or, with ``realtime``, SYNC paced by the wall clock at ``speed``
        (``busy_wait``: TimeMaster.run_realtime)."""
        n = self.scn.n_ticks if n_ticks is None else n_ticks

        def tick_hook(tick: int) -> None:
            if on_tick is not None:
                on_tick(tick)
            if progress is not None and tick % 2000 == 0:
                progress(tick, n)

        if realtime:
            self.recorder.batch_frames = REALTIME_BATCH_FRAMES
        start = time.perf_counter()
        try:
            if realtime:
                self.realtime = self.master.run_realtime(0, n, speed, self.pump, tick_hook, busy_wait).summary()
                if self.remote_participants:
                    self.settle()
                else:
                    self.pump()
            elif self.remote_participants:
                self.master.run_lockstep(0, n, self.pump, tick_hook, wait=self.wait)
                self.settle()
            else:
                self.master.run_lockstep(0, n, self.pump, tick_hook)
                self.pump()
        finally:
            self.wall_s = time.perf_counter() - start
            self.close()

    def bus_model(self) -> dict | None:
        """The arbitration model's figures (bus/arbitration.py ``Arbiter.summary``), None when the
        bus does not model it."""
        arbiter = getattr(self.buses[0], "arbiter", None)
        return None if arbiter is None else arbiter.summary()

    def rejects(self) -> dict[str, dict[str, int]]:
        out = {h.name: dict(h.rejects) for h in self.hosts}
        out["time_master"] = dict(self.master.rejects)
        return out

    def close(self) -> None:
        self.recorder.close()
        for bus in self.buses:
            bus.shutdown()
