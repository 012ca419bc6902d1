"""F Prime style declarations: each application says in one place what it offers.

    parameters  tunable values with bounds (gains, limits, filter settings, sensor enables)
    telemetry   named channels with units, updated by the application
    events      named, with a severity and a message format, kept in a bounded log
    commands    named, with typed bounded arguments and a handler; refused with a reason

The ground link (issue 5: MAVLink) exposes exactly these; nothing else is reachable from outside.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any, Callable

from bus.checks import is_finite_real

SEVERITIES = ("DEBUG", "INFO", "WARNING", "ERROR", "FATAL")


@dataclass(frozen=True)
class Param:
    name: str
    default: float
    minimum: float
    maximum: float
    doc: str = ""


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class EventType:
    name: str
    severity: str
    fmt: str


@dataclass(frozen=True)
class Arg:
    name: str
    minimum: float
    maximum: float


@dataclass(frozen=True)
class CommandType:
    name: str
    args: tuple[Arg, ...]
    handler: str                  # method name on the component
    modes: tuple[str, ...] = ()   # modes in which it is allowed (empty: any)
    doc: str = ""


@dataclass
class Event:
    t_s: float
    name: str
    severity: str
    text: str


class CommandRefused(Exception):
    """A command or parameter change that was not carried out; the message says why."""


class Component:
    """Holds the values behind the declarations. Subclasses set PARAMS, CHANNELS, EVENTS, COMMANDS."""
    PARAMS: tuple[Param, ...] = ()
    CHANNELS: tuple[Channel, ...] = ()
    EVENTS: tuple[EventType, ...] = ()
    COMMANDS: tuple[CommandType, ...] = ()

    def __init__(self, overrides: dict[str, float] | None = None,
                 on_event: Callable[[Event], None] | None = None) -> None:
        self._param_types = {p.name: p for p in self.PARAMS}
        self._event_types = {e.name: e for e in self.EVENTS}
        self._commands = {c.name: c for c in self.COMMANDS}
        self.params: dict[str, float] = {p.name: p.default for p in self.PARAMS}
        self.tlm: dict[str, Any] = {c.name: 0.0 for c in self.CHANNELS}
        self.events: deque[Event] = deque(maxlen=1000)
        self.event_count = 0
        self.on_event = on_event
        for name, value in (overrides or {}).items():
            try:
                self.set_param(name, value)
            except CommandRefused as exc:
                raise ValueError(str(exc)) from None

    def set_param(self, name: str, value: float) -> None:
        p = self._param_types.get(name)
        if p is None:
            raise CommandRefused(f"unknown parameter {name!r}")
        if not is_finite_real(value, p.minimum, p.maximum):
            raise CommandRefused(f"parameter {name} = {value!r} out of range, expected {p.minimum} .. {p.maximum}")
        self.params[name] = float(value)

    def emit(self, t_s: float, name: str, /, **kw: Any) -> Event:
        # positional-only: an event may have a field called "name" (AdcsApp COMMAND)
        et = self._event_types[name]
        ev = Event(t_s, name, et.severity, et.fmt.format(**kw))
        self.events.append(ev)
        self.event_count += 1
        if self.on_event is not None:
            self.on_event(ev)
        return ev

    def command(self, name: str, args: tuple[float, ...] = (), mode: str | None = None) -> str:
        """Run a command; returns its result text or raises CommandRefused with the reason."""
        c = self._commands.get(name)
        if c is None:
            raise CommandRefused(f"unknown command {name!r}; known: {', '.join(sorted(self._commands))}")
        if len(args) != len(c.args):
            raise CommandRefused(f"{name} takes {len(c.args)} argument(s) "
                                 f"({', '.join(a.name for a in c.args)}), got {len(args)}")
        for a, v in zip(c.args, args):
            if not is_finite_real(v, a.minimum, a.maximum):
                raise CommandRefused(f"{name}: {a.name} = {v!r} out of range, expected {a.minimum} .. {a.maximum}")
        if c.modes and mode not in c.modes:
            raise CommandRefused(f"{name} is not allowed in mode {mode}; allowed in {', '.join(c.modes)}")
        return getattr(self, c.handler)(*args)
