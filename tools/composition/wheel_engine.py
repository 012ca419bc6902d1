"""The wheel slice on the tick engine (bus/c/engine.c): the same nodes and the same bus log as
tools/composition/wheel_system.py's python-can run, with the 5 ms path in C.

On the engine, in the hosts' order (each node's slot): the plant host's stand and wheels as one C
node (plant/c/wheel_stand.c, its PWM checked by the plant host's C checks) and TICK_DONE_PLANT; the
flight host's test sequence and OBC wheel driver as Python nodes, the three wheel controllers as C
nodes (flightsw/wheel/c/rwc.c through rwc_node.c, under the flight host's C checks) when
``[wheel] firmware = "c"`` or as Python nodes otherwise, and TICK_DONE_OBC. The Python nodes step
every tick (the driver stamps telemetry with its tick), so the engine hands over each tick's rows:
the Python nodes get theirs through a bus/host.py NodeHost's checks, the recorder (bus/buslog.py) all
of them, the arbitration model (bus/arbitration.py) each tick's, which must fit (a tick that would
overflow the bus needs the python-can path: ``--engine python``).

python-can stays at every boundary: real-time pacing, an interface other than ``lockstep``, SecOC
and fault injection run tools/composition/wheel_system.py (:func:`wheel_system` picks).
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from bus.catalogue import Catalogue, default_catalogue
from bus.contract import TICKS_PER_S
from bus.engine_checks import RxChecks
from bus.nodes import AXES
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.c import AXIS_INDEX, State, load as load_firmware, wheel_controller
from flightsw.wheel.controller import ROTOR_INERTIA_NKGM2
from flightsw.wheel_command_timeline import WheelCommand, WheelCommandTimeline
from plant.c.wheel_stand import WheelStandC
from plant.devices.wheel import WheelNode, WheelStandNode
from tools.composition.engine import on_engine
from tools.composition.engine_build import wheel_slice_library
from tools.composition.engine_run import EngineRun, EngineSystem
from tools.composition.wheel_system import WheelRun, WheelSystem
from tools.scenario import Scenario

PLANT, TICK_DONE_PLANT, SEQUENCE, DRIVER, CONTROLLERS, TICK_DONE_OBC = 1, 5, 6, 7, 8, 11


def wheel_system(scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, record_truth: bool = True, realtime: bool = False):
    """The wheel slice on the engine the scenario chose and the run allows."""
    if on_engine(scn, interface, realtime):
        return WheelEngineSystem(scn, log_path, record_truth=record_truth, channel=channel)
    return WheelSystem(scn, interface, channel, log_path=log_path, record_truth=record_truth)


class WheelEngineSystem(EngineSystem):
    """The wheel slice on the tick engine; ``run`` returns the WheelSystem's WheelRun."""

    def __init__(self, scn: Scenario, log_path: Path | None = None, catalogue: Catalogue | None = None,
                 record_truth: bool = True, channel: str | None = None) -> None:
        self.scn = scn
        cat = catalogue or default_catalogue()
        library = wheel_slice_library()
        self.run_ = EngineRun(library, cat, scn["bus"], log_path, channel)
        e = self.run_.engine
        wp = scn.params("wheel")
        self.wheels = {a: WheelNode(cat, a, wp) for a in AXES}
        self.stand = WheelStandC(library, cat, WheelStandNode(self.wheels), self.wheels, scn.n_ticks)
        add_c_stand(self.run_, library, cat, self.stand, PLANT)
        e.add_tick_frame(TICK_DONE_PLANT, cat["TICK_DONE_PLANT"].frame_id)
        self.driver = WheelDriver(cat)
        timeline = [WheelCommand(round(e_["t_s"] * TICKS_PER_S), e_["axis"], e_["mode"], e_["value"])
                    for e_ in scn.timeline]
        python_nodes = [(SEQUENCE, WheelCommandTimeline(self.driver, timeline)), (DRIVER, self.driver)]
        if scn["wheel"]["firmware"] == "c":
            self.controllers = add_c_controllers(self.run_, library, cat, CONTROLLERS)   # kept: the engine points at them
        else:
            python_nodes += [(CONTROLLERS + k, wheel_controller(cat, a)) for k, a in enumerate(AXES)]
        e.add_tick_frame(TICK_DONE_OBC, cat["TICK_DONE_OBC"].frame_id)
        self.fsw = self.run_.add_python_host("flightsw", python_nodes)
        self.recorder = self.run_.recorder
        self.record_truth = record_truth
        self.run_data = WheelRun.zeros(scn.n_ticks)

    def _sample(self, tick: int) -> None:
        for a in AXES:
            self.run_data.tlm_rpm[a][tick] = self.driver.telemetry[a].speed_rpm

    def run(self, n_ticks: int | None = None, realtime: bool = False, speed: float = 1.0,
            progress=None, busy_wait: bool = False) -> WheelRun:
        self.lockstep_only(realtime)
        n = self.scn.n_ticks if n_ticks is None else n_ticks
        d = self.run_data
        self.run_.run(n, self._sample if self.record_truth else None, progress)
        if self.record_truth:
            for i, a in enumerate(AXES):
                d.speed_rad_s[a][:n] = self.stand.speed_rad_s[:n, i]
                d.duty[a][:n] = self.stand.duty[:n, i]
        d.wall_s, d.realtime, d.frames = self.wall_s, None, self.recorder.frames
        d.bus_load_pct = self.run_.bus_model()["bus_load_pct"]
        d.rejects = self.run_.rejects()
        return d


def add_c_stand(run: EngineRun, library: Path, cat: Catalogue, stand: WheelStandC, slot: int) -> None:
    """The wheels as one C node (plant/c/wheel_stand.c) in ``slot``, taking their PWM commands under
    the plant host's C checks."""
    checks = run.c_checks["plant"] = RxChecks(cat, library)
    node = run.engine.add_c_node(slot, 1, 0, stand.receive, stand.step, stand.address)
    run.engine.set_checks(node, checks.address)
    for fid in stand.pwm_ids:
        run.engine.subscribe(node, fid)


def add_c_controllers(run: EngineRun, library: Path, cat: Catalogue, first_slot: int) -> dict[str, State]:
    """The three wheel controllers in C (rwc.c through rwc_node.c) in slots ``first_slot`` .. + 2,
    under the flight host's C checks; their states by axis, which the caller keeps for the run."""
    firmware = load_firmware()
    lib = ctypes.CDLL(str(library))
    receive, step = (ctypes.cast(getattr(lib, f), ctypes.c_void_p).value for f in ("rwc_node_receive", "rwc_node_step"))
    checks = run.c_checks["flightsw"] = RxChecks(cat, library)
    states = {}
    for k, a in enumerate(AXES):
        st = states[a] = State()
        firmware.rwc_init(ctypes.pointer(st), AXIS_INDEX[a], ROTOR_INERTIA_NKGM2, 0)
        n = run.engine.add_c_node(first_slot + k, 1, 0, receive, step, ctypes.addressof(st))
        run.engine.set_checks(n, checks.address)
        for name in ("SYNC", f"RW_ENC_{a}", f"RW_CMD_{a}"):
            run.engine.subscribe(n, cat[name].frame_id)
    return states
