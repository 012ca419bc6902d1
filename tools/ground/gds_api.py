"""A pytest integration API in the spirit of F Prime's GDS test API, over the MAVLink link.

``FlightTestApi`` builds flight software and plant on a bus (lockstep, one process), puts the
flight link on 127.0.0.1, and drives simulation time itself, one 5 ms tick at a time, so every
timeout is in *simulation* seconds and holds at any speed of the machine:

    api.await_telemetry("HEARTBEAT.custom_mode", lambda v: v == 1, timeout_s=30)
    api.send_and_assert_command("SET_MODE", 0)                      # COMMAND_ACK ACCEPTED
    api.assert_telemetry_sequence([("HEARTBEAT.custom_mode", lambda v: v == 0),
                                   ("ADCS_WHEELS.mode[0]", lambda v: v == 2)], timeout_s=5)

A field is ``MESSAGE.field`` or ``MESSAGE.field[i]``; a failed wait raises AssertionError with the
last value seen.
"""
from __future__ import annotations

import re
import secrets
from typing import Any, Callable

from bus.catalogue import default_catalogue
from bus.contract import MAGNETIC_PERIOD_TICKS, TICK_S, TICKS_PER_S
from flightsw.tmtc.link import MavlinkLink
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.ground.station import GroundLink
from tools.composition.plant_system import PlantSystem

_FIELD = re.compile(r"^([A-Z0-9_]+)\.([a-z0-9_]+)(?:\[(\d+)\])?$")


class FlightTestApi:
    def __init__(self, scenario_name: str = "mission", overrides: dict | None = None, interface: str | None = None,
                 channel: str | None = None, key: bytes | None = None, windows: bool = True) -> None:
        scn = scenario.load(scenario_name, overrides)
        if not windows:
            scn.windows.clear()
        self.scn = scn
        self.key = key or secrets.token_bytes(32)
        nodes, self.app = build_flight(default_catalogue(), scn)
        self.link = MavlinkLink(self.app, "udpin:127.0.0.1:0", self.key)
        nodes.append(self.link)
        self.system = PlantSystem(scn, interface, channel, flight_nodes=nodes)
        self.link.host = self.system.fsw
        self.ground = GroundLink(f"udpout:127.0.0.1:{self.link.port}", self.key)
        self.ground.heartbeat()
        self.tick = 0
        self.history: list = []          # every message received, in order
        self.latest: dict[str, Any] = {}

    @property
    def t_s(self) -> float:
        return self.tick * TICK_S

    def close(self) -> None:
        self.ground.close()
        self.link.close()
        self.system.close()

    def step(self, n: int = 1) -> list:
        """Run ``n`` ticks; returns the messages that arrived meanwhile."""
        got = []
        for _ in range(n):
            if self.tick >= self.scn.n_ticks:
                raise AssertionError(f"the scenario ended at {self.t_s:g} s")
            self.system.master.lockstep_tick(self.tick, self.system.pump)
            self.tick += 1
            if self.tick % TICKS_PER_S == 0:
                self.ground.heartbeat()
            for m in self.ground.drain():
                self.history.append(m)
                self.latest[m.get_type()] = m
                got.append(m)
        return got

    @staticmethod
    def value(m, field: str):
        match = _FIELD.match(field)
        if match is None:
            raise ValueError(f"telemetry field {field!r}: expected MESSAGE.field or MESSAGE.field[i]")
        v = getattr(m, match.group(2))
        return v[int(match.group(3))] if match.group(3) is not None else v

    def await_telemetry(self, field: str, predicate: Callable[[Any], bool], timeout_s: float = 10.0):
        """Step until a message carries ``field`` satisfying ``predicate``; its value."""
        name = field.split(".", 1)[0]
        last = None
        end = self.tick + round(timeout_s / TICK_S)
        while self.tick < end:
            for m in self.step():
                if m.get_type() == name:
                    last = self.value(m, field)
                    if predicate(last):
                        return last
        raise AssertionError(f"{field}: no value satisfied the predicate within {timeout_s:g} s "
                             f"(simulation); last seen {last!r}")

    def assert_telemetry_sequence(self, steps: list[tuple[str, Callable[[Any], bool]]], timeout_s: float = 10.0):
        """Each (field, predicate) in turn, all within ``timeout_s`` of simulation time."""
        end_t = self.t_s + timeout_s
        return [self.await_telemetry(f, p, max(end_t - self.t_s, TICK_S)) for f, p in steps]

    def set_param(self, name: str, value: float, timeout_s: float = 1.0) -> float:
        """PARAM_SET (signed) by MAVLink id; the value the flight software answered with."""
        g = self.ground
        g.send(g.mod.MAVLink_param_set_message(1, 1, name.encode("ascii"), float(value), g.mod.MAV_PARAM_TYPE_REAL32))
        end = self.tick + round(timeout_s / TICK_S)
        while self.tick < end:
            for m in self.step():
                if m.get_type() == "PARAM_VALUE" and str(m.param_id) == name:
                    return m.param_value
        raise AssertionError(f"PARAM_SET {name}: no PARAM_VALUE within {timeout_s:g} s (simulation)")

    def step_to_phase(self, phase: int, period: int = MAGNETIC_PERIOD_TICKS) -> None:
        """Step until ``tick % period == phase`` (e.g. just after an ADCS cycle: one a magnetic period)."""
        self.step((phase - self.tick) % period)

    def send_command(self, name: str, *args: float) -> None:
        from flightsw.tmtc.commands import COMMAND_IDS
        p = [float(a) for a in args] + [0.0] * (7 - len(args))
        self.ground.send(self.ground.mod.MAVLink_command_long_message(1, 1, COMMAND_IDS[name], 0, *p))

    def send_and_assert_command(self, name: str, *args: float, result: str = "ACCEPTED", timeout_s: float = 1.0):
        """Send a signed command; assert its COMMAND_ACK has MAV_RESULT_<result>; the ACK."""
        from flightsw.tmtc.commands import COMMAND_IDS
        self.send_command(name, *args)
        want = getattr(self.ground.mod, f"MAV_RESULT_{result}")
        end = self.tick + round(timeout_s / TICK_S)
        while self.tick < end:
            for m in self.step():
                if m.get_type() == "COMMAND_ACK" and m.command == COMMAND_IDS[name]:
                    assert m.result == want, (f"{name}: MAV_RESULT {m.result}, expected {result}; "
                                              f"{[t for _, _, t in self.ground.texts[-3:]]}")
                    return m
        raise AssertionError(f"{name}: no COMMAND_ACK within {timeout_s:g} s (simulation)")
