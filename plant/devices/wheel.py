"""Reaction wheel hardware emulator: DC motor driven by PWM duty, 12-bit encoder, CAN node.

Motor (first order, REFERENCE.md Fig. 4.5 numbers): with duty u in [-1, 1] and rotor speed w,

    Iw dw/dt = Ts u - (Ts / w_nl) w - Tc sign(w) - b w

Ts = Iw w_nl / tau is the stall torque (88.1e-6 * 451 / 8 = 4.97 mNm), Ts / w_nl the back-EMF
damping, so without friction the time constant is tau = 8 s and full duty runs at w_nl = 451 rad/s
(D = 0.4 settles at 1722 rpm). The 8 s and 451 rad/s were measured on a real wheel and so already
contain its friction; Coulomb Tc and viscous b are extra (aging, a fault), 0 by default.
Within a step the duty is constant and the linear part is solved exactly:

    w(t) = w_ss + (w0 - w_ss) e^(-t/tau_e),  tau_e = Iw / (Ts/w_nl + b),  w_ss = (Ts u - Tc sign) tau_e / Iw

Encoder: angle = floor(theta * 4096 / 2 pi) mod 4096, sampled on SYNC and sent as RW_ENC with an
8-bit sample counter. The motor driver holds the last PWM frame; after ``pwm_timeout_s`` without
one it coasts (duty 0), as a driver watchdog would.

Fault: a wheel whose axis is in ``seized_axes`` has a jammed bearing from the start: the rotor does
not turn relative to the body and the motor's torque is reacted inside the bearing, so none reaches
the body (the rotor must start at rest; its tiny relative drift from the body's own acceleration is
not cancelled).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from bus.catalogue import Catalogue
from bus.transmitter import Transmitter

TWO_PI = 2.0 * math.pi
ENCODER_COUNTS = 4096
COUNTS_PER_RAD = ENCODER_COUNTS / TWO_PI
PWM_FULL_SCALE = 1023


@dataclass(frozen=True)
class WheelParams:
    """Wheel parameters; defaults from REFERENCE.md (seed and derived rows)."""
    rotor_inertia_kg_m2: float = 88.1e-6
    no_load_speed_rad_s: float = 451.0
    time_constant_s: float = 8.0
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s: float = 0.0
    initial_speed_rad_s: float = 0.0
    pwm_timeout_s: float = 0.5
    seized_axes: str = ""                 # fault: wheels with a jammed bearing, e.g. "Y"

    _RANGES = {"rotor_inertia_kg_m2": (1e-7, 1e-2), "no_load_speed_rad_s": (1.0, 2000.0),
               "time_constant_s": (0.01, 1000.0), "coulomb_friction_nm": (0.0, 0.01),
               "viscous_friction_nm_s": (0.0, 1e-3), "initial_speed_rad_s": (-600.0, 600.0),
               "pwm_timeout_s": (0.01, 10.0)}

    def __post_init__(self) -> None:
        for name, (lo, hi) in self._RANGES.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"wheel.{name}: {v!r} is out of range, expected {lo} .. {hi}")
        if not isinstance(self.seized_axes, str) or set(self.seized_axes) - set("XYZ"):
            raise ValueError(f"wheel.seized_axes: {self.seized_axes!r}, expected letters of XYZ (or empty)")

    @property
    def stall_torque_nm(self) -> float:
        return self.rotor_inertia_kg_m2 * self.no_load_speed_rad_s / self.time_constant_s

    @property
    def max_torque_nm(self) -> float:
        return self.stall_torque_nm


class WheelMotor:
    """The rotor and its motor: speed, angle, duty."""

    def __init__(self, params: WheelParams, seized: bool = False) -> None:
        self.p = params
        self.seized = seized
        self.speed_rad_s = params.initial_speed_rad_s
        self.angle_rad = 0.0
        self.duty = 0.0
        damping = params.stall_torque_nm / params.no_load_speed_rad_s + params.viscous_friction_nm_s
        self._tau_e = params.rotor_inertia_kg_m2 / damping
        self._inv_damping = 1.0 / damping
        self._dt = None
        self._decay = self._lag = 0.0

    def torque_nm(self, speed_rad_s: float | None = None) -> float:
        """Net torque on the rotor (motor minus friction) at the present duty, N m."""
        if self.seized:
            return 0.0
        w = self.speed_rad_s if speed_rad_s is None else speed_rad_s
        p = self.p
        drive = p.stall_torque_nm * self.duty
        sign = (w > 0) - (w < 0) if w != 0 else (drive > 0) - (drive < 0)
        friction = p.coulomb_friction_nm * sign if abs(drive) > p.coulomb_friction_nm or w != 0 else drive
        return drive - friction - (p.stall_torque_nm / p.no_load_speed_rad_s + p.viscous_friction_nm_s) * w

    def step(self, dt: float) -> None:
        """Advance the rotor alone (body held, as on a test stand) by ``dt`` seconds, exactly."""
        if self.seized:
            return
        p = self.p
        w0 = self.speed_rad_s
        drive = p.stall_torque_nm * self.duty
        ref = w0 if w0 != 0 else drive
        sign = (ref > 0) - (ref < 0)
        if w0 == 0 and abs(drive) <= p.coulomb_friction_nm:
            return                                          # static friction holds the rotor
        w_ss = (drive - p.coulomb_friction_nm * sign) * self._inv_damping
        if dt != self._dt:
            self._dt, self._decay = dt, math.exp(-dt / self._tau_e)
            self._lag = self._tau_e * (1.0 - self._decay)
        w1 = w_ss + (w0 - w_ss) * self._decay
        if p.coulomb_friction_nm and w1 * sign < 0:        # friction stops it, not reverses it
            w1 = 0.0
        self.angle_rad = (self.angle_rad + w_ss * dt + (w0 - w_ss) * self._lag) % TWO_PI
        self.speed_rad_s = w1

    def encoder_counts(self) -> int:
        return int(self.angle_rad * COUNTS_PER_RAD) % ENCODER_COUNTS


class WheelNode:
    """CAN node RW_<axis>: applies RW_PWM frames, sends RW_ENC every tick and HB_RW each second."""

    def __init__(self, catalogue: Catalogue, axis: str, params: WheelParams, tick_s: float,
                 standalone: bool = True, heartbeat_ticks: int = 200) -> None:
        self.axis = axis
        self.name = f"RW_{axis}"
        self.motor = WheelMotor(params, seized=axis in params.seized_axes)
        self.tick_s = tick_s
        self.standalone = standalone         # integrate the rotor here (test stand) or leave it to dynamics
        self._enc = Transmitter(catalogue[f"RW_ENC_{axis}"])
        self._hb = Transmitter(catalogue[f"HB_RW_{axis}"])
        self._pwm_timeout_ticks = max(1, round(params.pwm_timeout_s / tick_s))
        self._hb_ticks = heartbeat_ticks
        self._ticks_since_pwm = 0
        self.pwm_frames = 0

    def subscriptions(self):
        return {f"RW_PWM_{self.axis}": self._on_pwm}

    def _on_pwm(self, fields: tuple) -> None:
        duty, direction, _counter = fields
        self.motor.duty = (-duty if direction else duty) / PWM_FULL_SCALE
        self._ticks_since_pwm = 0
        self.pwm_frames += 1

    def on_sync(self, tick: int, send) -> None:
        motor = self.motor
        if self.standalone and tick > 0:
            motor.step(self.tick_s)
        self._ticks_since_pwm += 1
        if self._ticks_since_pwm > self._pwm_timeout_ticks:
            motor.duty = 0.0
        send(self._enc.frame(int(motor.angle_rad * COUNTS_PER_RAD) % ENCODER_COUNTS, 1))
        if tick % self._hb_ticks == 0:
            send(self._hb.frame(5))
