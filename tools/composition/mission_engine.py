"""The mission on the tick engine: tools/composition/plant_system.py's nodes, the same bus log.

The plant and the flight software are built as for python-can (PlantSystem, whose buses are then
closed unused); on the engine, in the hosts' order: the plant's torquer and spacecraft (Python),
its three wheels as one C node (plant/c/wheel_stand.c, reading the rotors from the spacecraft
gyrostat's C twin, their motors the spacecraft's torque source), its sensors (Python) and
TICK_DONE_PLANT; the flight software's nodes in Python, the wheel controllers in C
(flightsw/wheel/c/rwc.c through rwc_node.c) with ``[wheel] firmware = "c"``, and TICK_DONE_OBC.
:func:`mission_system` picks this or the python-can PlantSystem (real time, another interface,
SecOC, the MAVLink link, fault injection or another set-up hook stay on python-can).
"""
from __future__ import annotations

from pathlib import Path

from bus.nodes import AXES
from plant.c import STATE_LEN, gyro_state
from plant.c.wheel_stand import WheelStandC
from tools.composition import engine
from tools.composition.engine_build import wheel_slice_library
from tools.composition.engine_run import EngineRun, EngineSystem
from tools.composition.plant_system import PlantSystem
from tools.composition.wheel_engine import add_c_controllers, add_c_stand
from tools.scenario import Scenario


def on_engine(scn: Scenario, interface: str | None, realtime: bool, python_can_only: bool) -> bool:
    """Whether this mission run goes on the tick engine: engine.py's ``on_engine``, no link or set-up
    hook (``python_can_only``) and the step-mean wheel forcing the gyrostat's C twin has."""
    return (engine.on_engine(scn, interface, realtime) and not python_can_only
            and not scn.params("spacecraft").resolve_wheel_forcing)


def mission_system(scn: Scenario, interface: str | None, channel: str | None, log_path: Path | None,
                   flight_nodes: list, realtime: bool = False, python_can_only: bool = False):
    """The mission's composition on the engine the scenario chose and the run allows."""
    if on_engine(scn, interface, realtime, python_can_only):
        return MissionEngineSystem(scn, log_path, flight_nodes, channel)
    return PlantSystem(scn, interface, channel, log_path=log_path, flight_nodes=flight_nodes)


class MissionEngineSystem(EngineSystem):
    """PlantSystem's attributes and run on the tick engine."""

    def __init__(self, scn: Scenario, log_path: Path | None, flight_nodes: list, channel: str | None = None) -> None:
        built = PlantSystem(scn, "lockstep", flight_nodes=flight_nodes)   # the nodes, as python-can would run them
        for bus in built.buses.values():
            bus.shutdown()
        self.scn = scn
        cat = built.catalogue
        self.truth, self.world, self.torquer = built.truth, built.world, built.torquer
        self.spacecraft, self.wheels, self.sensors = built.spacecraft, built.wheels, built.sensors
        gyro = self.spacecraft.gyro
        twin = gyro.twin
        if twin is None:
            raise ValueError("the tick engine needs the spacecraft gyrostat's C twin (step-mean wheel forcing)")
        library = wheel_slice_library()
        run = self.run_ = EngineRun(library, cat, scn["bus"], log_path, channel)
        e = run.engine
        twin.io[0:STATE_LEN] = gyro_state(gyro)             # the wheels read it before the first step
        self.wheels_c = WheelStandC(library, cat, None, self.wheels, 0, twin.io_address)
        self.wheels_c.attach_motors(self.wheels)
        plant_python, slot = [], 1
        wheel_nodes = set(map(id, self.wheels.values()))
        for node in built.hosts["plant"].nodes:
            if id(node) not in wheel_nodes:
                plant_python.append((slot, node))
            elif node is self.wheels["X"]:
                add_c_stand(run, library, cat, self.wheels_c, slot)
            else:
                continue                                  # Y and Z: the same C node
            slot += 1
        e.add_tick_frame(slot, cat["TICK_DONE_PLANT"].frame_id)
        slot += 1
        flight_python = []
        controllers = [n for n in flight_nodes if getattr(n, "firmware", None) == "c"]
        for node in flight_nodes:
            if node not in controllers:
                flight_python.append((slot, node))
                slot += 1
        if controllers:
            if [c.axis for c in controllers] != list(AXES) or flight_nodes[-3:] != controllers:
                raise ValueError("the tick engine takes the three C wheel controllers last in the flight host")
            self.controllers = add_c_controllers(run, library, cat, slot)    # kept: the engine points at them
            slot += 3
        e.add_tick_frame(slot, cat["TICK_DONE_OBC"].frame_id)
        self.plant = run.add_python_host("plant", plant_python)
        self.fsw = run.add_python_host("flightsw", flight_python)
        self.recorder = run.recorder
        self.realtime = None

    def run(self, n_ticks: int | None = None, on_tick=None, progress=None, realtime: bool = False,
            speed: float = 1.0, busy_wait: bool = False) -> None:
        self.lockstep_only(realtime)
        self.run_.run(self.scn.n_ticks if n_ticks is None else n_ticks, on_tick, progress)
