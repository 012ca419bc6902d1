"""F Prime style declarations: each application says in one place what it offers.

    parameters  tunable values with bounds (gains, limits, filter settings, sensor enables)
    telemetry   named channels with a type and a unit: stored (the application writes ``tlm[name]``)
                or derived (``source``: a method of the component, evaluated only when read)
    events      named, with a severity and a message format, kept in a bounded log; listeners
                (``add_event_listener``) hear each one
    commands    named, with typed bounded arguments and a handler; refused with a reason

The ground link (issue 5: MAVLink, flightsw/tmtc/link.py) exposes exactly these and reads nothing
else: ``channel(name)`` gives a channel's value in its declared type, ``PARAMS`` / ``set_param``,
``COMMANDS`` / ``command``, ``add_event_listener``.

Channel types (F Prime style): ``f32`` (a float; no value yet = NaN), ``i32`` (an int; none = 0),
``bool``, ``text`` (none = ""), and arrays ``f32[n]`` / ``i32[n]`` (no value, or the wrong length,
= n NaNs / zeros). ``channel_problems()`` lists stored values that do not fit their type (a test
runs the mission and expects none).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from bus.checks import is_finite_real

SEVERITIES = ("DEBUG", "INFO", "WARNING", "ERROR", "FATAL")


@dataclass(frozen=True)
class Param:
    name: str
    default: float
    minimum: float
    maximum: float
    doc: str = ""


_SCALARS = ("f32", "i32", "bool", "text")


def _kind(type_: str) -> tuple[str, int]:
    """``"f32[3]"`` -> ("f32", 3); ``"f32"`` -> ("f32", 0)."""
    base, _, n = type_.partition("[")
    if base not in _SCALARS or (n and (base not in ("f32", "i32") or not n[:-1].isdigit() or not n.endswith("]"))):
        raise ValueError(f"channel type {type_!r}, expected one of {', '.join(_SCALARS)} or f32[n] / i32[n]")
    return base, int(n[:-1]) if n else 0


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def typed_value(type_: str, value) -> Any:
    """``value`` in the channel type ``type_`` (the "no value" of the type where it has none)."""
    base, n = _kind(type_)
    if base == "text":
        return value if isinstance(value, str) else ""
    if base == "bool":
        return bool(value) if isinstance(value, (bool, np.bool_)) else False
    empty = math.nan if base == "f32" else 0
    conv = float if base == "f32" else int
    if n == 0:
        return conv(value) if _is_number(value) and (base == "f32" or math.isfinite(value)) else empty
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != n \
            or not all(_is_number(x) and (base == "f32" or math.isfinite(x)) for x in value):
        return [empty] * n
    return [conv(x) for x in value]


def fits(type_: str, value) -> bool:
    """Whether a stored value is of the channel type (None, or 0.0 before the first write, is "no value")."""
    if value is None or (isinstance(value, float) and value == 0.0 and type_ != "f32"):
        return True
    base, n = _kind(type_)
    if base == "text":
        return isinstance(value, str)
    if base == "bool":
        return isinstance(value, (bool, np.bool_))
    number = (lambda x: _is_number(x)) if base == "f32" else (lambda x: isinstance(x, (int, np.integer))
                                                               and not isinstance(x, bool))
    if n == 0:
        return number(value)
    return isinstance(value, (list, tuple)) and len(value) == n and all(number(x) for x in value)


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str = ""
    doc: str = ""
    type: str = "f32"             # f32, i32, bool, text, f32[n], i32[n]
    source: str = ""              # derived: a method of the component giving the value; "" stored

    def __post_init__(self) -> None:
        _kind(self.type)          # ValueError for a type outside the list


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
        self._channels = {c.name: c for c in self.CHANNELS}
        self.tlm: dict[str, Any] = {c.name: 0.0 for c in self.CHANNELS if not c.source}
        self.events: deque[Event] = deque(maxlen=1000)
        self.event_count = 0
        self.on_event = on_event
        self._event_listeners: list[Callable[[Event], None]] = []
        for name, value in (overrides or {}).items():
            try:
                self.set_param(name, value)
            except CommandRefused as exc:
                raise ValueError(str(exc)) from None

    def channel(self, name: str) -> Any:
        """The value of channel ``name`` in its declared type (derived channels computed now)."""
        c = self._channels[name]
        return typed_value(c.type, getattr(self, c.source)() if c.source else self.tlm.get(name))

    def channel_problems(self) -> list[str]:
        """The stored and derived channels whose current value is not of their declared type."""
        out = []
        for c in self.CHANNELS:
            v = getattr(self, c.source)() if c.source else self.tlm.get(c.name)
            if not fits(c.type, v):
                out.append(f"{c.name}: {v!r} is not {c.type}")
        return out

    def add_event_listener(self, listener: Callable[[Event], None]) -> None:
        """``listener(event)`` is called for every event from now on (after ``on_event``)."""
        self._event_listeners.append(listener)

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
        for listener in self._event_listeners:
            listener(ev)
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
