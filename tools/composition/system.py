"""The one composed run: node hosts on python-can buses chosen by name, one time master, one bus
recorder, and the run loop (lockstep, or SYNC paced by the wall clock) every composition shares.

Buses by name: ``buses["master"]`` (the time master's), ``buses["recorder"]``, one per host under the
host's name (``"plant"``, ``"flightsw"``), ``buses["frame_log"]`` when a frame log is kept. The
constructor opens them, in the order given, before the composition builds its nodes; ``compose``
then puts the hosts, the time master and the recorder on them. (Opened first on purpose: a
socketcand client may miss frames sent right after it connects, and building the plant takes long
enough that SYNC 0 never comes that early.)

Options a run can take instead of reaching into the composition:
    ``inject_faults(rules, seed)``  every host's (or the named hosts') traffic through a
                                    bus/fault_injector.py FaultInjectorBus (host k's seed: seed + k)
    ``add_nodes(host, nodes)``      more nodes on a host (a babbling node, bus/babbler.py)
    ``silence(node_name)``          the node of that name leaves its host (a dead device)
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Iterable

from bus.arbitration import REALTIME_BULK_TICKS
from bus.buslog import REALTIME_BATCH_FRAMES, BusRecorder
from bus.catalogue import Catalogue
from bus.clock import TimeMaster
from bus.fault_injector import FaultInjectorBus, FaultRule
from bus.host import Node, NodeHost
from bus.transport import open_bus, wait_readable

SETTLE_QUIET_S = 0.1        # after the last tick: the bus is quiet this long when other processes are done
PROGRESS_TICKS = 2000       # progress(tick, n) every this many ticks


class Composition:
    """Hosts of nodes (``hosts``: name -> (nodes, tick-done frame)) on named buses, run by a time master."""

    def __init__(self, catalogue: Catalogue, interface: str, channel: str,
                 bus_order: Iterable[str], bus_options: dict | None = None, log_channel: str | None = None) -> None:
        """``log_channel``: the channel name the bus log shows (the run's, without the private suffix an
        in-process run adds to ``channel``); default ``channel``."""
        self.catalogue = catalogue
        self.log_channel = str(log_channel or channel)
        self.buses = {name: open_bus(interface, channel, **dict(bus_options or {})) for name in bus_order}
        self.hosts: dict[str, NodeHost] = {}

    def compose(self, hosts: dict[str, tuple[list[Node], str]], bitrate: int, log_path: Path | None = None,
                remote_participants: Iterable[str] = (), secoc_config=None) -> None:
        """The hosts (name -> (nodes, tick-done frame)) on their buses, the time master, the recorder;
        ``secoc_config``: the hosts and the master authenticate command and time frames (bus/secoc.py), None: off."""
        expected = {"master", "recorder", *hosts}
        if not expected <= set(self.buses):
            raise ValueError(f"buses {list(self.buses)}: must include {', '.join(sorted(expected))}")
        catalogue = self.catalogue
        self.hosts = {name: NodeHost(self.buses[name], catalogue, list(nodes), done, name, secoc_config)
                      for name, (nodes, done) in hosts.items()}
        self.remote_participants = list(remote_participants)
        participants = [done for _, done in hosts.values()] + self.remote_participants
        self.master = TimeMaster(self.buses["master"], catalogue, participants, secoc_config=secoc_config)
        self.recorder = BusRecorder(self.buses["recorder"], log_path, channel=self.log_channel, bitrate=bitrate)
        self.frame_log = None               # a FrameLog on buses["frame_log"], set by the composition
        self.wall_s = 0.0
        self.realtime: dict | None = None      # RealtimeReport.summary() of a real-time run

    def bus_model(self) -> dict | None:
        """The arbitration model's figures (bus/arbitration.py ``Arbiter.summary``), None when the
        bus does not model it."""
        arbiter = getattr(self.buses["recorder"], "arbiter", None)
        return None if arbiter is None else arbiter.summary()

    # ------------------------------------------------------------------ options of a run
    def inject_faults(self, rules: list[FaultRule], seed: int = 1, hosts: Iterable[str] | None = None) -> list:
        """Route the named hosts' (default: every host's) traffic through a fault injector; the host's
        own nodes get its frames from the injector too (what they send is what the bus carries); a
        bus with the arbitration model (bus/arbitration.py) hands a host its own frames back itself,
        so the injector does not echo them a second time."""
        names = list(self.hosts) if hosts is None else list(hosts)
        injectors = []
        for k, (name, host) in enumerate(self.hosts.items()):
            if name not in names:
                continue
            modelled = getattr(host.bus, "arbiter", None) is not None
            injector = FaultInjectorBus(host.bus, rules, seed=seed + k,
                                        echo=None if modelled else host.deliver_locally)
            self.buses[name] = host.bus = injector
            host.keep_local = False
            injectors.append(injector)
        return injectors

    def add_nodes(self, host: str, nodes: Iterable[Node]) -> None:
        """More nodes on host ``host`` from the next tick on."""
        self.hosts[host].nodes.extend(nodes)

    def node(self, name: str) -> Node | None:
        """The node called ``name`` on any host (None if there is none)."""
        return next((n for h in self.hosts.values() for n in h.nodes if getattr(n, "name", "") == name), None)

    def silence(self, name: str) -> None:
        """The node called ``name`` leaves its host: it sends nothing from now on."""
        for host in self.hosts.values():
            victim = next((n for n in host.nodes if getattr(n, "name", "") == name), None)
            if victim is not None:
                host.nodes.remove(victim)
                return
        raise ValueError(f"silence: no node named {name!r} in the run")

    # ------------------------------------------------------------------ the run loop
    def pump(self) -> int:
        n = 0
        for host in self.hosts.values():
            n += host.poll()
        if self.frame_log is not None:
            self.frame_log.poll()
        return n + self.recorder.poll()

    def wait(self, max_s: float) -> None:
        """Block until one of this process's buses has input (participants in other processes)."""
        wait_readable(list(self.buses.values()), max_s)

    def settle(self, quiet_s: float = SETTLE_QUIET_S) -> None:
        """Record what other processes still send after the last tick, until the bus is quiet."""
        deadline = time.monotonic() + quiet_s
        while time.monotonic() < deadline:
            if self.pump() + self.master.collect(0.0):
                deadline = time.monotonic() + quiet_s
            else:
                self.wait(quiet_s)

    def run(self, n_ticks: int, on_tick: Callable[[int], None] | None = None, progress=None,
            realtime: bool = False, speed: float = 1.0, busy_wait: bool = False) -> None:
        """Ticks 0 .. n_ticks - 1 in lockstep (default) or, with ``realtime``, SYNC paced by the wall
        clock at ``speed`` (``busy_wait``: TimeMaster.run_realtime); the buses are closed after."""
        def tick_hook(tick: int) -> None:
            if on_tick is not None:
                on_tick(tick)
            if progress is not None and tick % PROGRESS_TICKS == 0:
                progress(tick, n_ticks)

        if realtime:
            self.recorder.batch_frames = REALTIME_BATCH_FRAMES
            arbiter = getattr(self.master.bus, "arbiter", None)
            if arbiter is not None:
                arbiter.bulk_ticks = REALTIME_BULK_TICKS
        start = time.perf_counter()
        try:
            if realtime:
                self.realtime = self.master.run_realtime(0, n_ticks, speed, self.pump, tick_hook, busy_wait).summary()
            elif self.remote_participants:
                self.master.run_lockstep(0, n_ticks, self.pump, tick_hook, wait=self.wait)
            else:
                self.master.run_lockstep(0, n_ticks, self.pump, tick_hook)
            if self.remote_participants:
                self.settle()
            else:
                self.pump()
        finally:
            self.wall_s = time.perf_counter() - start
            self.close()

    def rejects(self) -> dict[str, dict[str, int]]:
        out = {name: dict(h.rejects) for name, h in self.hosts.items()}
        out["time_master"] = dict(self.master.rejects)
        return out

    def close(self) -> None:
        """The recorder, the buses, and every node that holds a resource of its own (``shutdown``: a
        board's link and emulator, tools/composition/wheel_firmware.py)."""
        self.recorder.close()
        for host in self.hosts.values():
            for node in host.nodes:
                getattr(node, "shutdown", lambda: None)()
        for bus in self.buses.values():
            bus.shutdown()
