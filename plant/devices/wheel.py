"""Reaction wheel hardware emulator: DC motor driven by PWM duty, 12-bit encoder, CAN node.

Motor (first order, docs/reference.md Fig. 4.5 numbers): with duty u in [-1, 1] and rotor speed w,

    Iw dw/dt = Ts u - (Ts / w_nl) w - Tc sign(w) - b w

Ts = Iw w_nl / tau is the stall torque (Iw = 88.1e-6 kg m^2: 4.97 mNm), Ts / w_nl the back-EMF
damping, so without friction the time constant is tau = 8 s and full duty runs at w_nl = 451 rad/s
(D = 0.4 settles at 1722 rpm). The 8 s and 451 rad/s were measured on a real wheel and so already
contain its friction; Coulomb Tc and viscous b are extra (aging, a fault), 0 by default.
The motor gives torque; the rotor's speed and angle are integrated by the dynamics, their one
owner (plant/dynamics.py ``Gyrostat``: the spacecraft, or with ``body_held`` a test stand). For
a step of ``dt`` with the duty held, the motor's torque is the step mean of the exact solution
of the linear part on a held body,

    w(t) = w_ss + (w0 - w_ss) e^(-t/tau_e),  tau_e = Iw / (Ts/w_nl + b),  w_ss = (Ts u - Tc sign) tau_e / Iw
    torque = Iw (w(dt) - w0) / dt

so a held-torque integrator reproduces the motor's speed exactly at any step (and conserves
momentum exactly: the body gets the same torque's reaction). Coulomb friction stops a rotor,
it does not reverse it, and holds one whose drive is below it; a drive above it takes the rotor
through zero (the friction changes sign at the zero crossing inside the step).

Encoder: angle = floor(theta * 4096 / 2 pi) mod 4096 of the rotor angle read from the dynamics
on SYNC (``Gyrostat.wheel_angle_at``, interpolated inside a dynamics step), sent as RW_ENC with
an 8-bit sample counter. The motor driver holds the last PWM frame; after ``pwm_timeout_s`` without
one it coasts (duty 0), as a driver watchdog would.

Fault: a wheel whose axis is in ``seized_axes`` has a jammed bearing from the start: the rotor does
not turn relative to the body and the motor's torque is reacted inside the bearing, so none reaches
the body (the rotor must start at rest; its tiny relative drift from the body's own acceleration is
not cancelled).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from bus.catalogue import Catalogue
from bus.checks import is_finite_real
from bus.contract import ENCODER_COUNTS, HB_OPERATIONAL, HEARTBEAT_TICKS, PWM_FULL_SCALE, TICK_S
from bus.transmitter import Transmitter, heartbeat_transmitter
from plant.wheel_disturbances import ROTOR_INERTIA_KG_M2

TWO_PI = 2.0 * math.pi
COUNTS_PER_RAD = ENCODER_COUNTS / TWO_PI


@dataclass(frozen=True)
class WheelParams:
    """Wheel parameters; defaults from docs/reference.md (seed and derived rows)."""
    rotor_inertia_kg_m2: float = ROTOR_INERTIA_KG_M2    # seed (thesis Sec. 3.7.1)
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
            if not is_finite_real(v, lo, hi):
                raise ValueError(f"wheel.{name}: {v!r} is out of range, expected {lo} .. {hi}")
        if not isinstance(self.seized_axes, str) or set(self.seized_axes) - set("XYZ"):
            raise ValueError(f"wheel.seized_axes: {self.seized_axes!r}, expected letters of XYZ (or empty)")

    @property
    def stall_torque_nm(self) -> float:
        return self.rotor_inertia_kg_m2 * self.no_load_speed_rad_s / self.time_constant_s

    @property
    def max_torque_nm(self) -> float:
        return self.stall_torque_nm


def encoder_counts(angle_rad: float) -> int:
    """12-bit encoder reading of a rotor angle: ``floor(theta 4096 / 2 pi) mod 4096``."""
    return int(angle_rad * COUNTS_PER_RAD) % ENCODER_COUNTS


class RotorState(Protocol):
    """The owner of the rotors' state (plant/dynamics.py ``Gyrostat``)."""

    wheel_speed_rad_s: list[float]

    def wheel_angle_at(self, i: int, t_s: float) -> float: ...


class WheelMotor:
    """The motor and its driver: duty in, torque on the rotor out (no rotor state of its own)."""

    def __init__(self, params: WheelParams, seized: bool = False) -> None:
        self.p = params
        self.seized = seized
        self.duty = 0.0
        damping = params.stall_torque_nm / params.no_load_speed_rad_s + params.viscous_friction_nm_s
        self._tau_e = params.rotor_inertia_kg_m2 / damping
        self._inv_damping = 1.0 / damping
        self._dt: float | None = None
        self._decay = 0.0

    def torque_nm(self, speed_rad_s: float, dt_s: float) -> float:
        """Mean net torque on the rotor over the next ``dt_s`` at the present duty, N m.

        ``Iw (w(dt) - w0) / dt`` of the exact first-order solution (module docstring), ``w0``
        the rotor speed relative to the body; 0 for a seized wheel.
        """
        if self.seized:
            return 0.0
        p = self.p
        w0 = speed_rad_s
        drive = p.stall_torque_nm * self.duty
        ref = w0 if w0 != 0 else drive
        sign = (ref > 0) - (ref < 0)
        if w0 == 0 and abs(drive) <= p.coulomb_friction_nm:
            return 0.0                                      # static friction holds the rotor
        w_ss = (drive - p.coulomb_friction_nm * sign) * self._inv_damping
        if dt_s != self._dt:
            self._dt, self._decay = dt_s, math.exp(-dt_s / self._tau_e)
        w1 = w_ss + (w0 - w_ss) * self._decay
        if p.coulomb_friction_nm and w1 * sign < 0:        # the rotor passes zero inside the step
            if abs(drive) <= p.coulomb_friction_nm:
                w1 = 0.0                                    # friction stops it, not reverses it
            else:                                           # the drive breaks it away the other way
                t_zero = self._tau_e * math.log((w0 - w_ss) / -w_ss)
                d = (drive > 0) - (drive < 0)
                w_ss2 = (drive - p.coulomb_friction_nm * d) * self._inv_damping
                w1 = w_ss2 * -math.expm1(-(dt_s - t_zero) / self._tau_e)
        return p.rotor_inertia_kg_m2 * (w1 - w0) / dt_s


class WheelNode:
    """CAN node RW_<axis>: applies RW_PWM frames, sends RW_ENC every tick and HB_RW each second."""

    def __init__(self, catalogue: Catalogue, axis: str, params: WheelParams,
                 heartbeat_ticks: int = HEARTBEAT_TICKS) -> None:
        self.axis = axis
        self.name = f"RW_{axis}"
        self.motor = WheelMotor(params, seized=axis in params.seized_axes)
        self.rotor: RotorState | None = None     # the owner of the rotor state: attach()
        self.index = "XYZ".index(axis)
        self._enc = Transmitter(catalogue[f"RW_ENC_{axis}"])
        self._hb = heartbeat_transmitter(catalogue[f"HB_RW_{axis}"])
        self._enc.spec.expect_payload("ANGLE", "VALID")
        self._pwm_fields = catalogue[f"RW_PWM_{axis}"].getter("DUTY", "DIR")
        self._pwm_timeout_ticks = max(1, round(params.pwm_timeout_s / TICK_S))
        self._hb_ticks = heartbeat_ticks
        self._ticks_since_pwm = 0
        self.pwm_frames = 0

    def attach(self, rotor: RotorState) -> None:
        """Read the rotor (speed, angle) from its owner, the dynamics that integrate it."""
        self.rotor = rotor

    @property
    def speed_rad_s(self) -> float:
        """The rotor's speed relative to the body, rad/s (from the owner)."""
        assert self.rotor is not None, f"{self.name}: no rotor attached"
        return self.rotor.wheel_speed_rad_s[self.index]

    def angle_rad(self, t_s: float) -> float:
        """The rotor's angle at ``t_s``, rad (from the owner)."""
        assert self.rotor is not None, f"{self.name}: no rotor attached"
        return self.rotor.wheel_angle_at(self.index, t_s)

    def subscriptions(self):
        return {f"RW_PWM_{self.axis}": self._on_pwm}

    def _on_pwm(self, fields: tuple) -> None:
        duty, direction = self._pwm_fields(fields)
        self.motor.duty = (-duty if direction else duty) / PWM_FULL_SCALE
        self._ticks_since_pwm = 0
        self.pwm_frames += 1

    def on_sync(self, tick: int, send) -> None:
        self._ticks_since_pwm += 1
        if self._ticks_since_pwm > self._pwm_timeout_ticks:
            self.motor.duty = 0.0
        send(self._enc.frame(encoder_counts(self.angle_rad(tick * TICK_S)), 1))
        if tick % self._hb_ticks == 0:
            send(self._hb.frame(HB_OPERATIONAL))


class WheelStandNode:
    """The wheels on a test stand (body held): their rotors' owner is a body-held ``Gyrostat``.

    Runs before the wheel nodes on every SYNC and advances the rotors by one tick with each
    motor's torque for that tick (``WheelMotor.torque_nm``), so the encoders read the angle at
    the tick.  Rotor inertias and initial speeds come from the wheel parameters.
    """

    def __init__(self, wheels: dict[str, WheelNode]) -> None:
        from plant.dynamics import Gyrostat, GyrostatParameters
        self.name = "PLANT test stand"
        self.wheels = [wheels[a] for a in ("X", "Y", "Z")]
        self.gyro = Gyrostat(
            GyrostatParameters(wheel_inertia_kgm2=tuple(w.motor.p.rotor_inertia_kg_m2 for w in self.wheels),
                               step_s=TICK_S, body_held=True),
            wheel_speed_rad_s=[0.0 if w.motor.seized else w.motor.p.initial_speed_rad_s for w in self.wheels])
        for w in self.wheels:
            w.attach(self.gyro)

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        if tick > 0:
            g = self.gyro
            g.step([w.motor.torque_nm(g.wheel_speed_rad_s[i], TICK_S) for i, w in enumerate(self.wheels)],
                   dt_s=TICK_S)


class BenchWheel:
    """One wheel on a bench without a bus (tests, analyses): its motor, and a body-held
    ``Gyrostat`` that owns the rotor state, stepped with the motor's torque."""

    def __init__(self, params: WheelParams, seized: bool = False) -> None:
        from plant.dynamics import Gyrostat, GyrostatParameters
        self.motor = WheelMotor(params, seized=seized)
        self.gyro = Gyrostat(GyrostatParameters(wheel_inertia_kgm2=(params.rotor_inertia_kg_m2,) * 3,
                                                body_held=True),
                             wheel_speed_rad_s=(0.0 if seized else params.initial_speed_rad_s, 0.0, 0.0))

    @property
    def duty(self) -> float:
        return self.motor.duty

    @duty.setter
    def duty(self, value: float) -> None:
        self.motor.duty = value

    @property
    def speed_rad_s(self) -> float:
        return self.gyro.wheel_speed_rad_s[0]

    @property
    def angle_rad(self) -> float:
        return self.gyro.wheel_angle_rad[0]

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` with the present duty (the motor's exact step-mean torque)."""
        self.gyro.step((self.motor.torque_nm(self.speed_rad_s, dt_s), 0.0, 0.0), dt_s=dt_s)

    def encoder_counts(self) -> int:
        return encoder_counts(self.angle_rad)
