"""A lockstep run on the tick engine: Python hosts beside the C nodes, the recorder, the bus model.

:class:`EngineRun` owns one :class:`bus.engine.TickEngine` in a library of C nodes
(tools/composition/engine_build.py). The composition adds its C nodes to ``engine`` and its Python
nodes by host (:meth:`add_python_host`: a bus/host.py NodeHost without a bus does their receive
checks and dispatch, today's generated codecs); :meth:`run` then loops: the engine runs until a
Python node has work, the new rows go to the recorder (bus/buslog.py), to the arbitration model
(bus/arbitration.py, which must never have to delay a frame: a tick that would overflow the bus
needs the python-can path) and to the Python hosts, the Python nodes due in that tick run in slot
order and what they send is pushed into the engine in their slot.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from bus.arbitration import Arbiter, tick_done_ids
from bus.buslog import BusRecorder
from bus.catalogue import Catalogue
from bus.engine import DONE, RING_FULL, TickEngine
from bus.frame import Frame
from bus.host import NodeHost
from bus.nodes import SYNC_ID
from bus.receiver import total_rejects
from tools.composition.system import PROGRESS_TICKS

OVERFLOW = ("{n} tick(s) overflowed the bus: the tick engine delivers every tick's frames in it; run this "
            "scenario with --engine python")
LOCKSTEP_ONLY = "the tick engine runs lockstep only: real time runs on python-can (--engine python)"


class EngineRun:
    """The engine, its Python hosts, the recorder and the bus model of one run."""

    def __init__(self, library: Path, catalogue: Catalogue, bus: dict,
                 log_path: Path | None = None, channel: str | None = None) -> None:
        """``bus``: the scenario's [bus] section (bit rate, transmit backlog, channel); ``channel``: the
        run's, which the bus log shows as the python-can path's does (default the scenario's)."""
        self.catalogue = catalogue
        self.engine = TickEngine(library, catalogue["SYNC"].frame_id)
        self.arbiter = Arbiter(bus["bitrate"], tick_done_ids(catalogue), bus["tx_backlog_frames"])
        self.recorder = BusRecorder(None, log_path, channel=channel or bus["channel"], bitrate=bus["bitrate"])
        self.hosts: dict[str, NodeHost] = {}
        self.c_checks: dict[str, object] = {}        # host name -> its C nodes' RxChecks
        self._python: list[tuple[int, object]] = []    # (slot, node)
        self._routes: dict[int, list[NodeHost]] = {}
        self.wall_s = 0.0

    def add_python_host(self, name: str, nodes: list[tuple[int, object]]) -> NodeHost:
        """Python nodes (slot, node) of host ``name``, stepped every tick (the contract declares no period)."""
        host = self.hosts[name] = NodeHost(None, self.catalogue, [n for _, n in nodes], None, name)
        for fid in host._routes:
            if fid != SYNC_ID:
                self._routes.setdefault(fid, []).append(host)
        for slot, node in nodes:
            index = self.engine.add_python(slot)
            for frame_name in node.subscriptions():
                self.engine.subscribe(index, self.catalogue[frame_name].frame_id)
            self._python.append((slot, node))
        self._python.sort(key=lambda p: p[0])
        return host

    def _take_rows(self) -> dict[NodeHost, list[Frame]]:
        arbiter, routes = self.arbiter, self._routes
        frames, mine = [], {h: [] for h in self.hosts.values()}
        for _tick, _slot, _seq, fid, data in self.engine.rows():
            frame = Frame(fid, data)
            frames.append(frame)
            if fid == SYNC_ID:
                arbiter.end_tick()
                arbiter.open_tick(fid, data)
                continue
            arbiter.queue(fid, data, None)
            for host in routes.get(fid, ()):
                mine[host].append(frame)
        self.recorder.add(frames)
        return mine

    def _deliver(self) -> None:
        for host, frames in self._take_rows().items():
            host.handle_all(frames)

    def run(self, n_ticks: int, on_tick: Callable[[int], None] | None = None, progress=None) -> None:
        """Ticks 0 .. n_ticks - 1; ``on_tick(tick)`` after the Python nodes of each tick ran."""
        e = self.engine
        sends = [(node, lambda f, slot=slot: e.push(slot, f.arbitration_id, f.data)) for slot, node in self._python]
        start = time.perf_counter()
        try:
            while (status := e.run(n_ticks)) != DONE:
                self._deliver()
                if status == RING_FULL:
                    continue
                tick = e.tick
                for node, send in sends:
                    node.on_sync(tick, send)
                if on_tick is not None:
                    on_tick(tick)
                if progress is not None and tick % PROGRESS_TICKS == 0:
                    progress(tick, n_ticks)
            self._deliver()                       # the last tick's frames, as the last pump
            self.arbiter.end_tick()
        finally:
            self.wall_s = time.perf_counter() - start
            self.recorder.close()
            e.close()
        if self.arbiter.stats.overflow_ticks:
            raise RuntimeError(OVERFLOW.format(n=self.arbiter.stats.overflow_ticks))

    def bus_model(self) -> dict:
        return self.arbiter.summary()

    def rejects(self) -> dict[str, dict[str, int]]:
        out = {name: total_rejects({"python": dict(h.rejects), "c": self.c_checks[name].rejects
                                    if name in self.c_checks else {}}) for name, h in self.hosts.items()}
        for name, checks in self.c_checks.items():
            out.setdefault(name, checks.rejects)
        out["time_master"] = {}
        return out


class EngineSystem:
    """What the compositions on the engine share (wheel_engine.py, mission_engine.py): their EngineRun
    ``run_``, its wall time, bus model and reject counters, and the refusal of real time."""

    engine_name = "c"
    run_: EngineRun

    @property
    def wall_s(self) -> float:
        return self.run_.wall_s

    def bus_model(self) -> dict:
        return self.run_.bus_model()

    def rejects(self) -> dict[str, dict[str, int]]:
        return self.run_.rejects()

    @staticmethod
    def lockstep_only(realtime: bool) -> None:
        """ValueError for a real-time run: the engine paces nothing by the wall clock."""
        if realtime:
            raise ValueError(LOCKSTEP_ONLY)
