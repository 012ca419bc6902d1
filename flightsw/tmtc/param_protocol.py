"""The MAVLink parameter protocol over every application parameter and the link's stream rates.

PARAM_REQUEST_LIST queues every parameter (a new request restarts the list; the link sends
PARAMS_PER_TICK a tick), PARAM_REQUEST_READ answers one (by id, or by index when param_index >= 0),
PARAM_SET sets one through its component's ``set_param`` (range-checked there) and answers with the
value it now has (unchanged when refused, with a STATUSTEXT saying why). Every value is REAL32.
Parameter ids: flightsw/tmtc/commands.py ``param_id`` (at most 16 characters).
"""
from __future__ import annotations

from collections import deque
from types import ModuleType
from typing import Callable

from flightsw.component import CommandRefused, Component
from flightsw.tmtc.commands import param_id

PARAMS_PER_TICK = 8               # PARAM_VALUE answers to a list request, paced


def text_field(raw) -> str:
    """A char[] field as text (pymavlink gives str or bytes), NULs stripped, non-printables escaped."""
    t = raw.decode("ascii", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)
    t = t.rstrip("\x00")
    return t if t.isprintable() else repr(t)


class ParamProtocol:
    """The parameter table of ``components`` (applications first) and its protocol; ``send`` sends a
    message, ``statustext(severity, text)`` queues a text, ``for_us(m)`` tells a message addressed here."""

    def __init__(self, mod: ModuleType, components: tuple[Component, ...], send: Callable,
                 statustext: Callable[[int, str], None], for_us: Callable[[object], bool]) -> None:
        self.mod, self.send, self.statustext, self.for_us = mod, send, statustext, for_us
        self.table: list[tuple[str, str, Component]] = []     # (MAVLink id, our name, owning component)
        for comp in components:
            for p in comp.PARAMS:
                self.table.append((param_id(p.name), p.name, comp))
        ids = [pid for pid, _, _ in self.table]
        if len(set(ids)) != len(ids):
            raise ValueError("MAVLink parameter ids are not unique (flightsw/tmtc/commands.py PARAM_SHORT_IDS)")
        self.index = {pid: i for i, pid in enumerate(ids)}
        self.queue: deque[int] = deque()

    def flush(self) -> None:
        """Send up to PARAMS_PER_TICK of the listed parameters still to go."""
        for _ in range(min(PARAMS_PER_TICK, len(self.queue))):
            self.send_value(self.queue.popleft())

    def request_list(self, m) -> None:
        if self.for_us(m):
            self.queue = deque(range(len(self.table)))     # a new request restarts the list

    def lookup(self, m) -> int | None:
        if getattr(m, "param_index", -1) >= 0 and m.get_type() == "PARAM_REQUEST_READ":
            return m.param_index if m.param_index < len(self.table) else None
        raw = m.param_id
        pid = (raw.decode("ascii", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)).rstrip("\x00")
        return self.index.get(pid)

    def _addressed(self, m, what: str) -> int | None:
        """The index of the parameter ``m`` (a ``what`` message) names, if it is for us; a refusal
        text when the parameter is unknown."""
        if not self.for_us(m):
            return None
        i = self.lookup(m)
        if i is None:
            self.statustext(4, f"{what} refused: unknown parameter {text_field(m.param_id)}")
        return i

    def request_read(self, m) -> None:
        i = self._addressed(m, "PARAM_REQUEST_READ")
        if i is not None:
            self.send_value(i)

    def set(self, m) -> None:
        i = self._addressed(m, "PARAM_SET")
        if i is None:
            return
        pid, name, comp = self.table[i]
        try:
            comp.set_param(name, float(m.param_value))
        except CommandRefused as exc:
            self.statustext(4, f"PARAM_SET {pid} refused: {exc}")
        self.send_value(i)

    def deny(self, m) -> None:
        """A PARAM_SET refused before it was tried: answer with the unchanged value (if known)."""
        i = self.lookup(m)
        if i is not None:
            self.send_value(i)

    def send_value(self, i: int) -> None:
        pid, name, comp = self.table[i]
        self.send(self.mod.MAVLink_param_value_message(
            pid.encode("ascii"), float(comp.params[name]), self.mod.MAV_PARAM_TYPE_REAL32, len(self.table), i))
