"""OBC driver of the three wheel controllers: RW_CMD out every 100 ms, RW_TLM in.

The command is repeated every speed-loop period: it doubles as the controller's keep-alive
(the controller idles after 1 s without one). With SecOC on (``secoc_config``, bus/secoc.py) it is
sent as the authenticated RW_CMD_<axis>_AUTH. Telemetry is kept as received, raw, with the tick it
arrived; ``speed_rpm`` and ``ref_rpm`` convert with the RW_TLM SPEED and REF scales of the DBC
(read once from the catalogue; today 0.0114 rpm and 0.5 rpm LSB). A wheel whose telemetry is older
than ``stale_ticks`` is reported stale.
"""
from __future__ import annotations

from dataclasses import dataclass

from bus import secoc
from bus.catalogue import Catalogue
from bus.contract import PWM_FULL_SCALE, WHEEL_COMMAND_TICKS, cycle_ticks
from bus.nodes import AXES

MODES = {"idle": 0, "duty": 1, "speed": 2, "torque": 3}
COMMAND_TICKS = WHEEL_COMMAND_TICKS          # 100 ms (RW_CMD cycle, bus/contract.py)
DEFAULT_STALE_TICKS = 3 * cycle_ticks("RW_TLM_X")   # three missed telemetry frames (60)


@dataclass
class WheelTelemetry:
    """The last RW_TLM of one wheel, raw, with the DBC's scales to read it in rpm."""
    speed_lsb_rpm: float            # RW_TLM SPEED scale, rpm per raw count (from the DBC)
    ref_lsb_rpm: float              # RW_TLM REF scale, rpm per raw count (from the DBC)
    speed_raw: int = 0
    duty: int = 0
    mode: int = 0
    status: int = 0
    ref_raw: int = 0
    tick: int = -1                  # driver tick it arrived, -1 none yet

    @property
    def speed_rpm(self) -> float:
        """Filtered wheel speed, rpm."""
        return self.speed_raw * self.speed_lsb_rpm

    @property
    def ref_rpm(self) -> float:
        """The controller's speed reference, rpm."""
        return self.ref_raw * self.ref_lsb_rpm

    @property
    def duty_fraction(self) -> float:
        """Duty in [-1, 1] (RW_TLM DUTY, 1/1023 LSB)."""
        return self.duty / PWM_FULL_SCALE


def setpoint_raw(mode: str, value: float) -> int:
    """Engineering setpoint to RW_CMD raw units: duty fraction, rpm, or N m."""
    if mode not in MODES:
        raise ValueError(f"wheel mode must be one of {sorted(MODES)}, got {mode!r}")
    if value != value:
        raise ValueError(f"wheel {mode} setpoint is NaN")
    scale = {"idle": 0.0, "duty": float(PWM_FULL_SCALE), "speed": 2.0, "torque": 1e6}[mode]
    return round(value * scale)


def tlm_scales_rpm(catalogue: Catalogue, axis: str) -> tuple[float, float]:
    """rpm per raw count of RW_TLM_<axis> SPEED and REF, from the DBC (which must say rpm)."""
    spec = catalogue[f"RW_TLM_{axis}"]
    scales = []
    for name in ("SPEED", "REF"):
        s = spec.signal(name)
        if s.unit != "rpm" or s.offset != 0:
            raise ValueError(f"{spec.name}.{name}: {s.unit!r} with offset {s.offset} in the DBC; "
                             "this driver reads rpm without offset")
        scales.append(s.scale)
    return scales[0], scales[1]


class WheelDriver:
    """The OBC's view of the wheels."""

    def __init__(self, catalogue: Catalogue, axes: tuple[str, ...] = AXES, stale_ticks: int = DEFAULT_STALE_TICKS,
                 secoc_config: secoc.SecOcConfig | None = None) -> None:
        self.name = "OBC wheel driver"
        self.axes = axes
        for a in axes:
            catalogue[f"RW_CMD_{a}"].expect_payload("MODE", "SETPOINT")
        self._cmd = {a: secoc.sender(catalogue, f"RW_CMD_{a}", secoc_config) for a in axes}
        self._tlm_fields = {a: catalogue[f"RW_TLM_{a}"].getter("SPEED", "DUTY", "MODE", "STATUS", "REF") for a in axes}
        self.command = {a: (0, 0) for a in axes}
        self.telemetry = {a: WheelTelemetry(*tlm_scales_rpm(catalogue, a)) for a in axes}
        self.stale_ticks = stale_ticks
        self.tick = 0

    def subscriptions(self):
        return {f"RW_TLM_{a}": self._tlm_handler(a) for a in self.axes}

    def _tlm_handler(self, axis: str):
        tlm = self.telemetry[axis]
        named = self._tlm_fields[axis]

        def handle(fields: tuple) -> None:
            tlm.speed_raw, tlm.duty, tlm.mode, tlm.status, tlm.ref_raw = named(fields)
            tlm.tick = self.tick
        return handle

    def set(self, axis: str, mode: str, value: float) -> None:
        """Command a wheel in engineering units (sent with the next 100 ms command frame)."""
        self.command[axis] = (MODES[mode], setpoint_raw(mode, value))

    def stale(self, axis: str) -> bool:
        return self.tick - self.telemetry[axis].tick > self.stale_ticks

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        if tick % COMMAND_TICKS == COMMAND_TICKS - 1:
            for axis in self.axes:
                mode, sp = self.command[axis]
                secoc.send_frame(send, self._cmd[axis], mode, sp)
