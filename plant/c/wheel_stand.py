"""The wheels as a C node of the tick engine (plant/c/wheel_stand.c): on their stand or in the spacecraft.

:class:`WheelStandC` mirrors ``wheel_stand_t`` and fills it from the Python nodes it stands for
(plant/devices/wheel.py: a :class:`WheelStandNode` and its three :class:`WheelNode`), so both start
from the same numbers: the body-held gyrostat's parameters and state, each motor's derived
constants, the frame layouts of the DBC. The library comes from whoever links the engine
(tools/composition/engine_build.py); the engine calls ``wheel_stand_receive`` / ``wheel_stand_step``
with :attr:`address` as their context. ``speed_rad_s`` and ``duty`` log each tick's rotor speeds
and duties (what the Python wheel slice samples after each tick).
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from bus.cbuild import CBuildError, exported_layout
from bus.contract import HB_OPERATIONAL, HEARTBEAT_TICKS, PWM_FULL_SCALE
from bus.engine import Codec, codec_of
from bus.nodes import AXES
from plant.c import STATE_LEN, Params, gyro_params, gyro_state
from plant.devices.wheel import COUNTS_PER_RAD, ENCODER_COUNTS

_d, _u8, _u32, _i64 = ctypes.c_double, ctypes.c_uint8, ctypes.c_uint32, ctypes.c_int64


class Motor(ctypes.Structure):
    """ws_motor_t."""
    _fields_ = [("stall_torque_nm", _d), ("coulomb_friction_nm", _d), ("inv_damping", _d), ("tau_e", _d),
                ("rotor_inertia_kg_m2", _d), ("duty", _d), ("dt", _d), ("decay", _d), ("seized", _u8),
                ("has_dt", _u8)]


class Stand(ctypes.Structure):
    """wheel_stand_t, its layout checked against the library's ws_layout[]."""
    _fields_ = [("gp", Params), ("gs", _d * STATE_LEN), ("motor", Motor * 3), ("enc", Codec * 3),
                ("hb", Codec * 3), ("pwm", Codec * 3), ("enc_counter", _i64 * 3), ("hb_counter", _i64 * 3),
                ("ticks_since_pwm", _u32 * 3), ("pwm_timeout_ticks", _u32 * 3), ("pwm_frames", _u32 * 3),
                ("counts_per_rad", _d), ("heartbeat_ticks", _u32), ("pwm_full_scale", _u32),
                ("encoder_counts", _u32), ("hb_state", _u8), ("pwm_duty", _u8), ("pwm_dir", _u8),
                ("speed_log", ctypes.POINTER(_d)), ("duty_log", ctypes.POINTER(_d)), ("n_log", _u32),
                ("rotor", ctypes.c_void_p), ("owns_rotor", _u8)]


class MotorC:
    """A wheel's motor in C as the Python motor's callers see it (``torque_nm``, ``duty``, ``seized``,
    ``p``): the spacecraft computes its torques with the motor whose duty the C wheel node sets."""

    def __init__(self, lib: ctypes.CDLL, motor: Motor, python_motor) -> None:
        self._m, self._torque = motor, lib.ws_motor_torque
        self._address = ctypes.addressof(motor)
        self.p, self.seized = python_motor.p, python_motor.seized

    @property
    def duty(self) -> float:
        return self._m.duty

    def torque_nm(self, speed_rad_s: float, dt_s: float) -> float:
        """``WheelMotor.torque_nm`` (ws_motor_torque: the same bits)."""
        return self._torque(self._address, speed_rad_s, dt_s)


class WheelStandC:
    """The wheels in C, started from the Python nodes' state: on their stand (``stand``, which then
    owns the rotors; logs ``n_log`` ticks), or in the spacecraft (``rotor``: the address of the
    spacecraft gyrostat's C state, plant/c ``GyrostatC.io``), whose Python motors are then replaced
    by :class:`MotorC` (:meth:`attach_motors`)."""

    def __init__(self, library: Path, catalogue, stand, wheels: dict, n_log: int, rotor: int | None = None) -> None:
        lib = self.lib = ctypes.CDLL(str(library))
        lib.ws_motor_torque.argtypes = [ctypes.c_void_p, _d, _d]
        lib.ws_motor_torque.restype = _d
        layout = exported_layout(lib, "ws_layout")
        mine = [ctypes.sizeof(Stand), Stand.motor.offset, Stand.enc.offset, Stand.counts_per_rad.offset,
                Stand.speed_log.offset]
        if layout != mine:
            raise CBuildError(f"plant/c/wheel_stand.h layout {layout} differs from the wrapper's {mine}")
        s = self.state = Stand()
        if stand is not None:
            g = stand.gyro
            s.gp = gyro_params(g.coefficients, g.params.wheel_disturbances, True)
            s.gs[:] = gyro_state(g)
        if (stand is None) == (rotor is None):
            raise ValueError("the C wheels need either their stand or the spacecraft's rotor state")
        for i, a in enumerate(AXES):
            w = wheels[a]
            m, p = w.motor, w.motor.p
            s.motor[i] = Motor(p.stall_torque_nm, p.coulomb_friction_nm, m._inv_damping, m._tau_e,
                               p.rotor_inertia_kg_m2, m.duty, 0.0, 0.0, int(m.seized), 0)
            w._enc.spec.expect_payload("ANGLE", "VALID")
            s.enc[i], s.hb[i] = codec_of(w._enc.spec), codec_of(w._hb.spec)
            s.pwm[i] = codec_of(catalogue[f"RW_PWM_{a}"])
            s.enc_counter[i], s.hb_counter[i] = w._enc.counter, w._hb.counter
            s.ticks_since_pwm[i], s.pwm_timeout_ticks[i] = w._ticks_since_pwm, w._pwm_timeout_ticks
            if w._hb_ticks != HEARTBEAT_TICKS:
                raise ValueError(f"{w.name}: the C stand runs the contract's heartbeat")
        names = [sig.name for sig in catalogue["RW_PWM_X"].signals]
        s.pwm_duty, s.pwm_dir = names.index("DUTY"), names.index("DIR")
        s.counts_per_rad = COUNTS_PER_RAD
        s.heartbeat_ticks, s.pwm_full_scale, s.encoder_counts = HEARTBEAT_TICKS, PWM_FULL_SCALE, ENCODER_COUNTS
        s.hb_state = HB_OPERATIONAL
        self.speed_rad_s = np.zeros((n_log, 3))
        self.duty = np.zeros((n_log, 3))
        s.speed_log = self.speed_rad_s.ctypes.data_as(ctypes.POINTER(_d))
        s.duty_log = self.duty.ctypes.data_as(ctypes.POINTER(_d))
        s.n_log = n_log
        self.address = ctypes.addressof(s)
        s.owns_rotor = int(stand is not None)
        s.rotor = self.address + Stand.gs.offset if stand is not None else rotor
        self.python_motors = [wheels[a].motor for a in AXES]
        self.receive = ctypes.cast(lib.wheel_stand_receive, ctypes.c_void_p).value
        self.step = ctypes.cast(lib.wheel_stand_step, ctypes.c_void_p).value
        self.pwm_ids = [s.pwm[i].id for i in range(3)]

    def attach_motors(self, wheels: dict) -> None:
        """The wheels' Python motors replaced by the C ones (the spacecraft's torques come from them)."""
        for i, a in enumerate(AXES):
            wheels[a].motor = MotorC(self.lib, self.state.motor[i], self.python_motors[i])
