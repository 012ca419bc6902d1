"""The wheel controller firmware in C (rwc.c), run as a bus node through ctypes.

:class:`WheelControllerC` has the node contract and the attributes of the Python firmware's
:class:`flightsw.wheel.controller.WheelController` (the reference): ``subscriptions()`` hands the
fields the host's receiver checked to ``rwc_on_encoder`` / ``rwc_on_command``, ``on_sync`` calls
``rwc_step`` and sends the frames it packed (cantools' codec from the DBC, CRC and alive counters in
C). The library is built on first use if ``make setup`` did not (build.py). A scenario picks the
firmware with ``[wheel] firmware = "python" | "c"`` (:func:`wheel_controller`).
"""
from __future__ import annotations

import ctypes
import functools
from typing import Callable

from bus.catalogue import Catalogue
from bus.cbuild import exported_layout
from bus.frame import Frame
from bus.slcan_board import RX_REASONS, RX_SYNC
from flightsw.wheel.controller import ROTOR_INERTIA_NKGM2, WheelController

FIRMWARES = ("python", "c")
C_FIRMWARE_NO_SECOC = ('[wheel] firmware = "c" does not implement SecOC ([bus] secoc = true): it cannot '
                       'authenticate RW_PWM nor verify RW_CMD; use firmware = "python" or secoc = false')
AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
MAX_FRAMES = 3
RX_OK, RX_NOT_MINE = 0, 7      # rwc_receive's results; its reject reasons and RX_SYNC: the board protocol's

_i64, _i32, _u32, _u16, _u8 = ctypes.c_int64, ctypes.c_int32, ctypes.c_uint32, ctypes.c_uint16, ctypes.c_uint8


class State(ctypes.Structure):
    """Mirror of rwc_state_t (rwc.h), checked against the library's rwc_layout[] when loaded."""
    _fields_ = [("ramp_den", _i64), ("ramp_rem", _i64), ("tick", _i64), ("last_cmd_tick", _i64),
                ("y", _i32), ("u", _i32), ("y_prev", _i32), ("kp", _i32), ("ki", _i32), ("ref", _i32),
                ("setpoint", _i32), ("duty", _i32), ("enc_gaps", _u32), ("enc_age", _u32),
                ("rejected_commands", _u32), ("sync_tick", _u32), ("rx_last_sync", _u32),
                ("rx_pend_sync", _u32), ("rx_pend_run", _u32),
                ("rx_rejects", _u32 * 6), ("enc_angle", _u16), ("pend_angle", _u16), ("axis", _u8),
                ("phase", _u8), ("enc_counter", _u8), ("enc_referenced", _u8), ("pend", _u8),
                ("pend_valid", _u8), ("pend_counter", _u8), ("saturated", _u8), ("mode", _u8),
                ("status", _u8), ("cnt_pwm", _u8), ("cnt_tlm", _u8), ("cnt_hb", _u8), ("rx_last_enc", _u8),
                ("rx_last_cmd", _u8), ("rx_have", _u8), ("rx_cand_enc", _u8), ("rx_cand_cmd", _u8)]


class FrameC(ctypes.Structure):
    """rwc_frame_t."""
    _fields_ = [("id", _u16), ("len", _u8), ("data", _u8 * 8)]


@functools.cache
def load() -> ctypes.CDLL:
    """The firmware library (built if needed), with its argument types declared and layout checked."""
    from flightsw.wheel.c.build import FirmwareBuildError, library   # not at import: `python -m ...build`
    lib = ctypes.CDLL(str(library()))
    ps = ctypes.POINTER(State)
    lib.rwc_init.argtypes = [ps, _u8, _u32, _u8]
    lib.rwc_on_encoder.argtypes = [ps, _u16, _u8, _u8]
    lib.rwc_on_command.argtypes = [ps, _u8, _u8, ctypes.c_int16]
    lib.rwc_step.argtypes = [ps, _u32, ctypes.POINTER(FrameC)]
    lib.rwc_step.restype = _u8
    lib.rwc_receive.argtypes = [ps, _u16, ctypes.c_char_p, _u8]
    lib.rwc_receive.restype = ctypes.c_int
    lib.rwc_frame_crc.argtypes = [_u16, ctypes.c_char_p, _u8]
    lib.rwc_frame_crc.restype = _u8
    layout = exported_layout(lib, "rwc_layout")
    mine = [ctypes.sizeof(State), ctypes.sizeof(FrameC), *(getattr(State, f).offset for f, _ in State._fields_)]
    if layout != mine:
        raise FirmwareBuildError(f"rwc_state_t layout {layout} differs from the wrapper's State {mine}")
    return lib


class WheelControllerC:
    """One wheel controller running the C firmware; same contract and attributes as WheelController."""

    firmware = "c"

    def __init__(self, catalogue: Catalogue, axis: str, rotor_inertia_nkgm2: int = ROTOR_INERTIA_NKGM2,
                 loop_phase: int = 0) -> None:
        lib = load()
        self.axis = axis
        self.name = f"RWC_{axis}"
        self._enc_name, self._cmd_name = f"RW_ENC_{axis}", f"RW_CMD_{axis}"
        self._enc_fields = catalogue[self._enc_name].getter("ANGLE", "VALID", "COUNTER")   # rwc_on_encoder's order
        self._cmd_fields = catalogue[self._cmd_name].getter("MODE", "COUNTER", "SETPOINT")  # rwc_on_command's order
        self.st = State()
        self._p = ctypes.pointer(self.st)
        self._out = (FrameC * MAX_FRAMES)()
        lib.rwc_init(self._p, AXIS_INDEX[axis], rotor_inertia_nkgm2, loop_phase)
        self._enc, self._cmd, self._step = lib.rwc_on_encoder, lib.rwc_on_command, lib.rwc_step
        self._receive = lib.rwc_receive

    def subscriptions(self) -> dict[str, Callable[[tuple], None]]:
        return {self._enc_name: self._on_encoder, self._cmd_name: self._on_command}

    def _on_encoder(self, fields: tuple) -> None:
        self._enc(self._p, *self._enc_fields(fields))

    def _on_command(self, fields: tuple) -> None:
        self._cmd(self._p, *self._cmd_fields(fields))

    def on_sync(self, tick: int, send: Callable[[Frame], None]) -> None:
        out = self._out
        for i in range(self._step(self._p, tick, out)):
            f = out[i]
            send(Frame(f.id, bytes(f.data)[:f.len]))

    def receive(self, frame_id: int, data: bytes) -> int:
        """A raw frame through the firmware's own checks (rwc_receive, the MCU path): RX_* code."""
        return self._receive(self._p, frame_id, data, len(data))

    @property
    def rx_rejects(self) -> dict[str, int]:
        """rwc_receive's rejects by reason, named as bus/receiver.py names them."""
        return {r: n for r, n in zip(RX_REASONS, self.st.rx_rejects) if n}

    # the attributes the Python firmware exposes
    mode = property(lambda self: self.st.mode)
    setpoint = property(lambda self: self.st.setpoint)
    ref = property(lambda self: self.st.ref)
    duty = property(lambda self: self.st.duty)
    status = property(lambda self: self.st.status)
    tick = property(lambda self: self.st.tick)
    rejected_commands = property(lambda self: self.st.rejected_commands)

    def state(self) -> dict[str, int | bool | tuple | None]:
        """Every state field, named as :func:`python_state` names the Python firmware's."""
        s = self.st
        return {"encoder": (s.enc_angle, s.enc_counter, bool(s.enc_referenced), s.enc_gaps), "y": s.y,
                "loop": (s.u, s.y_prev, s.kp, s.ki, bool(s.saturated)), "mode": s.mode, "setpoint": s.setpoint,
                "ref": s.ref, "ramp_rem": s.ramp_rem, "duty": s.duty, "status": s.status, "tick": s.tick,
                "last_cmd_tick": None if s.last_cmd_tick < 0 else s.last_cmd_tick,
                "enc_pending": (s.pend_angle, s.pend_valid, s.pend_counter) if s.pend else None,
                "enc_age": s.enc_age, "rejected_commands": s.rejected_commands,
                "counters": (s.cnt_pwm, s.cnt_tlm, s.cnt_hb), "ramp_den": s.ramp_den, "phase": s.phase}


def python_state(c: WheelController) -> dict[str, int | bool | tuple | None]:
    """The Python firmware's state in :meth:`WheelControllerC.state`'s terms (tests compare them)."""
    e, lp = c.encoder, c.loop
    return {"encoder": (e.angle, e.counter, e.referenced, e.gaps), "y": c.filter.y,
            "loop": (lp.u, lp.y_prev, lp.kp, lp.ki, lp.saturated), "mode": c.mode, "setpoint": c.setpoint,
            "ref": c.ref, "ramp_rem": c._ramp_rem, "duty": c.duty, "status": c.status, "tick": c.tick,
            "last_cmd_tick": c._last_cmd_tick, "enc_pending": c._enc_pending, "enc_age": c._enc_age,
            "rejected_commands": c.rejected_commands,
            "counters": (c._pwm.counter, c._tlm.counter, c._hb.counter), "ramp_den": c._ramp_den,
            "phase": c._phase}


def wheel_controller(catalogue: Catalogue, axis: str, firmware: str = "python",
                     secoc_config=None) -> WheelController | WheelControllerC:
    """The wheel controller node of ``axis`` running the ``firmware`` a scenario chose; with SecOC on
    (``secoc_config``, bus/secoc.py) only the Python firmware, which authenticates its RW_PWM."""
    if firmware == "python":
        return WheelController(catalogue, axis, secoc_config=secoc_config)
    if firmware == "c":
        if secoc_config is not None:
            raise ValueError(C_FIRMWARE_NO_SECOC)
        from flightsw.wheel.c.build import FirmwareBuildError
        try:
            return WheelControllerC(catalogue, axis)
        except FirmwareBuildError as exc:       # a one-line refusal at the CLI, like other bad input
            raise ValueError(f'[wheel] firmware = "c": {exc}') from None
    raise ValueError(f"[wheel] firmware: {firmware!r}, expected one of {', '.join(FIRMWARES)}")
