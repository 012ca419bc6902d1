"""A sensor that fails: wraps any sensor emulator node and alters its data frames from ``at_s`` on,
as the device itself would after the failure. Counters and CRCs stay right (the fault is the
device's, not the bus's), so only the flight software's plausibility checks can see it.

    stuck   every data field of each frame repeats the values of the first frame of that id sent
            at or after ``at_s`` (a frozen output register: the measurement and its VALID flag)
    nan     the measurement is not a number: every measurement field (a signal with a unit or a
            scale other than 1) carries the field's "not a number" code (NAN_CODE: the most
            negative raw value of a signed field, the largest of an unsigned one), the pattern a
            device that encodes NaN in an integer field sends (assumed convention; a real
            sensor's interface control document names its own)

Heartbeats pass untouched (the device is alive, its output is wrong).
"""
from __future__ import annotations

from dataclasses import dataclass

import can

from bus.checks import is_finite_real
from bus.catalogue import Catalogue, FrameSpec, SignalSpec
from bus.contract import TICK_S

MODES = ("stuck", "nan")


def nan_code(sig: SignalSpec) -> int:
    """The raw "not a number" code of a field: -2^(n-1) signed, 2^n - 1 unsigned."""
    return -(1 << (sig.length - 1)) if sig.signed else (1 << sig.length) - 1


def is_measurement(sig: SignalSpec) -> bool:
    return bool(sig.unit) or sig.scale != 1


@dataclass(frozen=True)
class SensorFaultParams:
    mode: str
    at_s: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"sensor fault mode {self.mode!r}, expected one of {', '.join(MODES)}")
        if not is_finite_real(self.at_s, 0.0):
            raise ValueError(f"sensor fault at_s {self.at_s!r}, expected a time >= 0 s")


class FaultySensor:
    """A sensor node whose data frames fail as ``params`` says; the wrapped node runs unchanged."""

    def __init__(self, node, catalogue: Catalogue, data_frames: list[str], params: SensorFaultParams) -> None:
        self.node = node
        self.name = node.name
        self.params = params
        self._specs: dict[int, FrameSpec] = {catalogue[n].frame_id: catalogue[n] for n in data_frames}
        self._at_tick = round(params.at_s / TICK_S)
        self._held: dict[int, tuple] = {}
        self.altered = 0

    def subscriptions(self):
        return self.node.subscriptions()

    def on_sync(self, tick: int, send) -> None:
        if tick < self._at_tick:
            self.node.on_sync(tick, send)
            return

        def faulty_send(msg: can.Message) -> None:
            spec = self._specs.get(msg.arbitration_id)
            send(msg if spec is None else self._alter(spec, msg))
        self.node.on_sync(tick, faulty_send)

    def _alter(self, spec: FrameSpec, msg: can.Message) -> can.Message:
        fields = list(spec.unpack(bytes(msg.data)))
        c = spec.counter_index
        if self.params.mode == "stuck":
            held = self._held.setdefault(spec.frame_id, tuple(fields))
            fields = [fields[i] if i == c else held[i] for i in range(len(fields))]
        else:
            fields = [nan_code(s) if i != c and is_measurement(s) else fields[i]
                      for i, s in enumerate(spec.signals)]
        self.altered += 1
        return spec.message(*fields)
