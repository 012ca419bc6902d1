"""The plant's C twins, run through ctypes: the gyrostat's step-mean integrator (gyrostat.c, here)
and the wheels as a tick-engine node (wheel_stand.c, plant/c/wheel_stand.py).

:class:`GyrostatC` binds the C integrator to one :class:`plant.dynamics.Gyrostat`'s parameters:
``step`` copies the state in, calls ``gyro_step`` (``Gyrostat.step`` without sub-steps: body held,
no forcing, or forcing at its step mean) and copies it back, bit for bit what the Python step
gives (tests/plant/test_gyrostat_c.py). The library is built on first use (bus/cbuild.py);
:func:`available` says whether it could be, and why not.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path
from typing import Sequence

from bus.cbuild import CBuildError, exported_layout, shared_library

HERE = Path(__file__).resolve().parent
STATE_LEN = 28          # GYRO_STATE_LEN, gyro_state_t: q 4, w 3, om 3, th 3, t, seg_t0, seg_h, 4 x 3 segment values
STATIC, DYNAMIC, RIPPLE, RIPPLE_SCALES, BODY_HELD = 1, 2, 4, 8, 16

_d = ctypes.c_double
_d3, _d9 = _d * 3, _d * 9


class Params(ctypes.Structure):
    """Mirror of gyro_params_t (gyrostat.h), its size checked against the library's when loaded."""
    _fields_ = [("jeff", _d9), ("kinv", _d9), ("axes", _d9), ("iw", _d3), ("u", _d9), ("v", _d9),
                ("pos", _d9), ("us", _d), ("ud", _d), ("ripple_fraction", _d), ("max_torque_nm", _d),
                ("poles", _d), ("dynamic_phase", _d3), ("ripple_phase", _d3), ("flags", ctypes.c_uint32)]


@functools.cache
def load() -> ctypes.CDLL:
    """The twins' library (built if needed), argument types declared and layout checked."""
    lib = ctypes.CDLL(str(shared_library("planttwins", [HERE / "gyrostat.c"], [HERE / "gyrostat.h"])))
    lib.gyro_step_io.argtypes = [ctypes.c_void_p, ctypes.c_void_p]     # addresses: the cheapest call
    lib.gyro_step_io.restype = None
    lib.gyro_wheel_angle_at.argtypes = [ctypes.c_void_p, ctypes.c_int, _d]
    lib.gyro_wheel_angle_at.restype = _d
    layout = exported_layout(lib, "gyro_layout")
    size = STATE_LEN * ctypes.sizeof(_d)
    if layout != [ctypes.sizeof(Params), size, size]:
        raise CBuildError(f"plant/c/gyrostat.h layout {layout} differs from the wrapper's "
                          f"{[ctypes.sizeof(Params), size, size]}")
    return lib


def available() -> str | None:
    """None when the C twins load here, else the one-line reason they do not."""
    try:
        load()
    except (CBuildError, OSError) as exc:
        return str(exc).splitlines()[0]
    return None


def _flat(m: Sequence[Sequence[float]]) -> list[float]:
    return [float(x) for r in m for x in r]


def gyro_params(k, cfg, body_held: bool) -> Params:
    """gyro_params_t of a gyrostat: its coefficients (plant/gyrostat_coefficients.py) and its forcing."""
    p = Params()
    p.jeff[:], p.kinv[:], p.axes[:] = k.jeff_flat, k.kinv_flat, k.axes_flat
    p.iw[:] = k.iw
    p.u[:] = _flat([b[0] for b in k.basis])
    p.v[:] = _flat([b[1] for b in k.basis])
    p.pos[:] = _flat(k.pos)
    p.us, p.ud = cfg.static_imbalance_kgm, cfg.dynamic_imbalance_kgm2
    p.ripple_fraction, p.max_torque_nm, p.poles = cfg.ripple_fraction, cfg.max_torque_nm, cfg.motor_poles
    p.dynamic_phase[:] = [float(x) for x in cfg.dynamic_phase_rad]
    p.ripple_phase[:] = [float(x) for x in cfg.ripple_phase_rad]
    p.flags = (STATIC * cfg.static_imbalance_enabled | DYNAMIC * cfg.dynamic_imbalance_enabled
               | RIPPLE * cfg.torque_ripple_enabled | RIPPLE_SCALES * cfg.ripple_scales_with_torque
               | BODY_HELD * body_held)
    return p


def gyro_state(g) -> list[float]:
    """gyro_state_t of a ``Gyrostat``: its state and its last step's segment, in the C order."""
    seg = g.segment
    return [*g.q_bi, *g.w_bi_sbc, *g.wheel_speed_rad_s, *g.wheel_angle_rad, g.t_s, seg.t0, seg.h,
            *seg.th0, *seg.om0, *seg.dth, *seg.om1]


class GyrostatC:
    """The C step of one gyrostat: its parameters once, its state copied per call."""

    def __init__(self, k, cfg, body_held: bool) -> None:
        self.lib = load()
        p = self.params = gyro_params(k, cfg, body_held)
        self.io = (_d * (STATE_LEN + 7))()            # state, then tau_m, tau_e, h (gyro_step_io)
        self._p_addr, self._io_addr = ctypes.addressof(p), ctypes.addressof(self.io)

    def step(self, g, tau_m: Sequence[float], tau_e: Sequence[float], h: float) -> None:
        """``g.step(tau_m, tau_e, h)`` in C: ``g``'s state attributes in, the new ones out."""
        io = self.io
        io[0:14] = [*g.q_bi, *g.w_bi_sbc, *g.wheel_speed_rad_s, *g.wheel_angle_rad, g.t_s]
        io[28:35] = [*tau_m, *tau_e, h]
        self.lib.gyro_step_io(self._p_addr, self._io_addr)
        s = io[0:28]
        g.q_bi, g.w_bi_sbc, g.wheel_speed_rad_s, g.wheel_angle_rad = s[0:4], s[4:7], s[7:10], s[10:13]
        seg = g.segment
        g.t_s, seg.t0, seg.h = s[13], s[14], s[15]
        seg.th0, seg.om0, seg.dth, seg.om1 = s[16:19], s[19:22], s[22:25], s[25:28]

    @property
    def io_address(self) -> int:
        """Address of the state block (state, then tau_m, tau_e, h) that C code beside it may read."""
        return self._io_addr

    def wheel_angle_at(self, i: int, t_s: float) -> float:
        """``Gyrostat.wheel_angle_at`` in C, on the state of the last :meth:`step`."""
        return self.lib.gyro_wheel_angle_at(self._io_addr, i, t_s)
