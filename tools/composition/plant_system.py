"""Composes the plant: spacecraft dynamics, world, wheels, torquers and sensors as CAN nodes on
one host, with the time master and the bus recorder; optionally the flight nodes on another host
(the run loop, buses by name and fault hooks: tools/composition/system.py)."""
from __future__ import annotations

import importlib
import itertools
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from bus.catalogue import Catalogue, default_catalogue
from bus.contract import TICK_S
from bus.host import Node
from bus.nodes import AXES, CSS, FSS, MAG, STR
from bus.transport import model_options
from plant.devices.sensor_fault import FaultySensor, SensorFaultParams
from plant.devices.torquer import TorquerNode
from plant.devices.wheel import WheelNode
from plant.spacecraft import SpacecraftNode
from plant.truth import Truth
from plant.world.environment import World
from tools.composition.engine import engine_kind
from tools.composition.system import Composition
from tools.analysis.frame_log import FrameLog
from tools.scenario import Scenario

SENSORS = (  # section, module, node class, node id (seeds the device's own generator), data frames
    ("magnetometer", "plant.devices.magnetometer", "MagnetometerNode", MAG, ("MAG_DATA",)),
    ("css", "plant.devices.css", "CssNode", CSS, ("CSS_DATA",)),
    ("fss", "plant.devices.fss", "FssNode", FSS, ("FSS_DATA",)),
    ("star_tracker", "plant.devices.star_tracker", "StarTrackerNode", STR, ("STR_STAR1", "STR_STAR2", "STR_STAR3")),
)
SENSOR_FRAMES = {section: list(frames) for section, *_, frames in SENSORS}
_run_ids = itertools.count()


def make_world(scn: Scenario) -> World:
    w = {k: v for k, v in scn["world"].items() if v not in (None, "")}
    try:
        return World(**w)
    except ValueError as exc:
        raise ValueError(f"{scn.path.name} [world]: {exc}") from None


class PlantSystem(Composition):
    """The plant host (and, if given, the flight nodes on a host of their own) on named buses, run by
    a lockstep time master (tools/composition/system.py)."""

    engine_name = "python"          # python-can carries the 5 ms path (mission_engine.py: "c")

    def __init__(self, scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, flight_nodes: Iterable[Node] | None = None,
                 catalogue: Catalogue | None = None, frame_log: list[str] | None = None,
                 bus_options: dict | None = None, remote_participants: Iterable[str] = ()) -> None:
        """``bus_options``: extra python-can arguments (socketcand: host, port). ``remote_participants``:
        TICK_DONE frames of hosts in other processes (``TICK_DONE_OBC`` for `adcs plant`)."""
        self.scn = scn
        cat = catalogue or default_catalogue()
        interface = interface or scn["bus"]["interface"]
        channel = log_channel = channel or scn["bus"]["channel"]
        if interface in ("lockstep", "virtual"):
            channel = f"{channel}-plant-{next(_run_ids)}"
        flight_nodes = list(flight_nodes or [])
        order = ["master", "plant", "recorder"] + (["flightsw"] if flight_nodes else []) + \
            (["frame_log"] if frame_log else [])
        bus_options = {**(bus_options or {}), **model_options(interface, scn["bus"])}
        self.world = make_world(scn)            # before the buses: a [world] error leaves none open
        self.world.precompute(scn.n_ticks * TICK_S)
        super().__init__(cat, interface, channel, order, bus_options, log_channel)
        seed = scn["scenario"]["seed"]
        self.truth = Truth()
        self.wheels = {a: WheelNode(cat, a, scn.params("wheel")) for a in AXES}
        self.torquer = TorquerNode(cat, scn.params("torquer"))
        self.spacecraft = SpacecraftNode(scn.params("spacecraft"), self.world, self.wheels, self.torquer,
                                         self.truth, scn.params("wheel_disturbances"),
                                         compiled=None if engine_kind(scn) == "c" else False)
        step_ticks = self.spacecraft.step_ticks
        self.sensors: dict[str, Node] = {}
        for section, module, cls, node_id, frames in SENSORS:
            if section not in scn.sections or not scn[section]["enabled"]:
                continue
            period = round(1.0 / (scn[section]["rate_hz"] * TICK_S))
            if period % step_ticks:
                raise ValueError(f"[{section}].rate_hz {scn[section]['rate_hz']}: the sample period must be a "
                                 f"whole number of dynamics steps ({scn.params('spacecraft').step_s} s)")
            node_cls = getattr(importlib.import_module(module), cls)
            node = node_cls(cat, scn.params(section), self.truth, np.random.default_rng([seed, node_id]), period)
            if scn[section]["fault"] != "none":          # the device fails (plant/devices/sensor_fault.py)
                node = FaultySensor(node, cat, list(frames),
                                    SensorFaultParams(scn[section]["fault"], scn[section]["fault_at_s"]))
            self.sensors[section] = node
        plant_nodes = [self.torquer, self.spacecraft, *self.wheels.values(), *self.sensors.values()]
        hosts = {"plant": (plant_nodes, "TICK_DONE_PLANT")}
        if flight_nodes:
            hosts["flightsw"] = (flight_nodes, "TICK_DONE_OBC")
        self.compose(hosts, scn["bus"]["bitrate"], log_path, remote_participants, scn.secoc)
        self.plant = self.hosts["plant"]
        self.fsw = self.hosts.get("flightsw")
        if frame_log:
            self.frame_log = FrameLog(self.buses["frame_log"], cat, frame_log)

    def run(self, n_ticks: int | None = None, on_tick: Callable[[int], None] | None = None,
            progress=None, realtime: bool = False, speed: float = 1.0, busy_wait: bool = False) -> None:
        """The scenario's ticks (or ``n_ticks``): Composition.run."""
        super().run(self.scn.n_ticks if n_ticks is None else n_ticks, on_tick, progress, realtime, speed, busy_wait)
