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
import time
from pathlib import Path

import numpy as np

from bus.arbitration import Arbiter, tick_done_ids
from bus.buslog import BusRecorder
from bus.catalogue import Catalogue, default_catalogue
from bus.contract import TICKS_PER_S
from bus.engine import DONE, RING_FULL, TickEngine
from bus.engine_checks import RxChecks
from bus.frame import Frame
from bus.host import NodeHost
from bus.nodes import AXES, SYNC_ID
from bus.receiver import total_rejects
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.c import AXIS_INDEX, State, load as load_firmware, wheel_controller
from flightsw.wheel.controller import ROTOR_INERTIA_NKGM2
from flightsw.wheel_test import WheelCommand, WheelTestSequence
from plant.c.wheel_stand import WheelStandC
from plant.devices.wheel import WheelNode, WheelStandNode
from tools.composition.engine import engine_kind
from tools.composition.engine_build import wheel_slice_library
from tools.composition.system import PROGRESS_TICKS
from tools.composition.wheel_system import WheelRun, WheelSystem
from tools.scenario import Scenario

PLANT, TICK_DONE_PLANT, SEQUENCE, DRIVER, CONTROLLERS, TICK_DONE_OBC = 1, 5, 6, 7, 8, 11


def on_engine(scn: Scenario, interface: str | None, realtime: bool = False) -> bool:
    """Whether this wheel-step run goes on the tick engine (else python-can, wheel_system.py)."""
    return (engine_kind(scn) == "c" and not realtime and scn.secoc is None
            and (interface or scn["bus"]["interface"]) == "lockstep" and scn["bus"]["arbitration"])


def wheel_system(scn: Scenario, interface: str | None = None, channel: str | None = None,
                 log_path: Path | None = None, record_truth: bool = True, realtime: bool = False):
    """The wheel slice on the engine the scenario chose and the run allows."""
    if on_engine(scn, interface, realtime):
        return WheelEngineSystem(scn, log_path, record_truth=record_truth)
    return WheelSystem(scn, interface, channel, log_path=log_path, record_truth=record_truth)


class WheelEngineSystem:
    """The wheel slice on the tick engine; ``run`` returns the WheelSystem's WheelRun."""

    def __init__(self, scn: Scenario, log_path: Path | None = None, catalogue: Catalogue | None = None,
                 record_truth: bool = True) -> None:
        self.scn = scn
        self.engine_name = "c"
        cat = self.catalogue = catalogue or default_catalogue()
        tick_s = self.tick_s = scn.tick_s
        library = wheel_slice_library()
        wp = scn.params("wheel")
        self.wheels = {a: WheelNode(cat, a, wp, tick_s) for a in AXES}
        stand = WheelStandNode(self.wheels, tick_s)
        self.stand = WheelStandC(library, cat, stand, self.wheels, scn.n_ticks)
        self.driver = WheelDriver(cat)
        timeline = [WheelCommand(round(e["t_s"] * TICKS_PER_S), e["axis"], e["mode"], e["value"])
                    for e in scn.timeline]
        python_nodes = [(SEQUENCE, WheelTestSequence(self.driver, timeline)), (DRIVER, self.driver)]
        e = self.engine = TickEngine(library, cat["SYNC"].frame_id)
        self.plant_checks, self.fsw_checks = RxChecks(cat, library), RxChecks(cat, library)
        node = e.add_c_node(PLANT, 1, 0, self.stand.receive, self.stand.step, self.stand.address)
        e.set_checks(node, self.plant_checks.address)
        for fid in self.stand.pwm_ids:
            e.subscribe(node, fid)
        e.add_tick_frame(TICK_DONE_PLANT, cat["TICK_DONE_PLANT"].frame_id)
        self.controllers = {}
        if scn["wheel"]["firmware"] == "c":
            firmware = load_firmware()
            lib = ctypes.CDLL(str(library))
            receive, step = (ctypes.cast(getattr(lib, f), ctypes.c_void_p).value
                             for f in ("rwc_node_receive", "rwc_node_step"))
            for k, a in enumerate(AXES):
                st = self.controllers[a] = State()
                firmware.rwc_init(ctypes.pointer(st), AXIS_INDEX[a], ROTOR_INERTIA_NKGM2, 0)
                n = e.add_c_node(CONTROLLERS + k, 1, 0, receive, step, ctypes.addressof(st))
                e.set_checks(n, self.fsw_checks.address)
                for name in ("SYNC", f"RW_ENC_{a}", f"RW_CMD_{a}"):
                    e.subscribe(n, cat[name].frame_id)
        else:
            python_nodes += [(CONTROLLERS + k, wheel_controller(cat, a)) for k, a in enumerate(AXES)]
        e.add_tick_frame(TICK_DONE_OBC, cat["TICK_DONE_OBC"].frame_id)
        self.python_nodes = python_nodes
        self.fsw = NodeHost(None, cat, [n for _, n in python_nodes], None, "flightsw")
        for slot, n in python_nodes:
            index = e.add_python(slot)
            for frame_name in n.subscriptions():
                e.subscribe(index, cat[frame_name].frame_id)
        self._routes = frozenset(i for i in self.fsw._routes if i != SYNC_ID)
        bus = scn["bus"]
        self.arbiter = Arbiter(bus["bitrate"], tick_s, tick_done_ids(cat), bus["tx_backlog_frames"])
        self.recorder = BusRecorder(None, tick_s, log_path, bitrate=bus["bitrate"])
        self.record_truth = record_truth
        n = scn.n_ticks
        self.run_data = WheelRun(tick_s, {a: np.zeros(n) for a in AXES}, {a: np.zeros(n) for a in AXES},
                                 {a: np.zeros(n) for a in AXES})
        self.wall_s = 0.0

    def _take_rows(self) -> list[Frame]:
        """The engine's new rows: to the recorder and the arbitration model; the frames for the
        Python nodes (SYNC excluded: the engine steps them) are returned."""
        arbiter, routes, mine = self.arbiter, self._routes, []
        frames = []
        for _tick, _slot, _seq, fid, data in self.engine.rows():
            frame = Frame(fid, data)
            frames.append(frame)
            if fid == SYNC_ID:
                arbiter.end_tick()
                arbiter.open_tick(fid, data)
            else:
                arbiter.queue(fid, data, None)
                if fid in routes:
                    mine.append(frame)
        self.recorder.add(frames)
        return mine

    def run(self, n_ticks: int | None = None, realtime: bool = False, speed: float = 1.0,
            progress=None, busy_wait: bool = False) -> WheelRun:
        if realtime:
            raise ValueError("the tick engine runs lockstep only: real time runs on python-can (--engine python)")
        n = self.scn.n_ticks if n_ticks is None else n_ticks
        e, fsw, d = self.engine, self.fsw, self.run_data
        sends = [(node, slot, lambda f, slot=slot: e.push(slot, f.arbitration_id, f.data))
                 for slot, node in self.python_nodes]
        start = time.perf_counter()
        try:
            while (status := e.run(n)) != DONE:
                if status == RING_FULL:                # rows not read yet: read them, go on
                    fsw.handle_all(self._take_rows())
                    continue
                tick = e.tick
                fsw.handle_all(self._take_rows())
                for node, _slot, send in sends:
                    node.on_sync(tick, send)
                if self.record_truth:
                    for a in AXES:
                        d.tlm_rpm[a][tick] = self.driver.telemetry[a].speed_rpm
                if progress is not None and tick % PROGRESS_TICKS == 0:
                    progress(tick, n)
            fsw.handle_all(self._take_rows())          # the last tick's frames, as the last pump
            self.arbiter.end_tick()
        finally:
            self.wall_s = time.perf_counter() - start
            self.recorder.close()
            e.close()
        if self.arbiter.overflow_ticks:
            raise RuntimeError(f"{self.arbiter.overflow_ticks} tick(s) overflowed the bus: the tick engine "
                               "delivers every tick's frames in it; run this scenario with --engine python")
        if self.record_truth:
            for i, a in enumerate(AXES):
                d.speed_rad_s[a][:n] = self.stand.speed_rad_s[:n, i]
                d.duty[a][:n] = self.stand.duty[:n, i]
        d.wall_s, d.realtime, d.frames = self.wall_s, None, self.recorder.frames
        d.bus_load_pct = self.arbiter.summary()["bus_load_pct"]
        d.rejects = self.rejects()
        return d

    def rejects(self) -> dict[str, dict[str, int]]:
        fsw = total_rejects({"python": dict(self.fsw.rejects), "c": self.fsw_checks.rejects})
        return {"plant": self.plant_checks.rejects, "flightsw": fsw, "time_master": {}}
