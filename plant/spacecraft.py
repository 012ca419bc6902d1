"""The spacecraft: rigid body with three wheels and torquer coils in its orbit environment.

``SpacecraftNode`` runs first on every SYNC of the plant host. At each dynamics step boundary
(a tick that is a multiple of ``step_s``) it publishes the state at that time in ``Truth`` (so
the device emulators that sample on that tick see it), then advances the gyrostat
(plant/dynamics.py) to the next boundary with inputs held over the step:

    wheel motor torques  tau_i = WheelMotor.torque_nm(Omega_i)       (plant/devices/wheel.py)
    external torque      m_coils x B + GG + aero + SRP + m_res x B    (plant/disturbances.py)

``m_coils`` is the mean coil dipole over the step (coils switch on the 10 ms grid; a step of
50 ms sees the exact on-fraction), B, r, v, sun and density come from the world snapshot at the
step start (plant/world). The environmental torques (GG, aero, SRP: about 1e-7 N m, changing on
the orbit and attitude time scales) are re-evaluated every ``disturbance_step_s`` and held between. Between boundaries each wheel's encoder angle is interpolated for the
5 ms encoder frames with constant acceleration, theta(t) = theta0 + Omega0 t + (Omega1 - Omega0)
t^2 / (2 dt), exact for a held torque. The wheel duty commanded by PWM frames takes effect at
the next step boundary (at most one step late).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant import disturbances as dist
from plant.devices.torquer import TorquerNode
from plant.devices.wheel import WheelNode
from plant.dynamics import Gyrostat, GyrostatParameters, dcm_to_quat, mat_vec, quat_multiply, quat_to_dcm
from plant.truth import Truth
from plant.world.environment import World

EARTH_ROTATION_RAD_S = 7.2921150e-5      # IERS conventions, mean angular velocity of the Earth
DEG = math.pi / 180.0
AU_M = 1.495978707e11                    # IAU 2012 astronomical unit


@dataclass(frozen=True)
class SpacecraftParams:
    inertia_kg_m2: tuple[float, float, float] = (0.40, 0.45, 0.30)   # REFERENCE.md (Izz derived, Ixx, Iyy assumed)
    step_s: float = 0.05                     # plant/dynamics.py default (conservation < 1e-9 per orbit)
    initial_attitude: str = "orc"            # "orc": body aligned with ORC at start; or "quaternion"
    initial_q_bi: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    initial_rate_orc_deg_s: tuple[float, float, float] = (0.0, 0.0, 0.0)   # body rate relative to ORC
    initial_wheel_speed_rpm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity_gradient: bool = True
    aerodynamic: bool = True
    solar_pressure: bool = True
    residual_dipole_am2: tuple[float, float, float] = (0.0, 0.0, 0.0)   # assumed; 0 = off
    cp_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.01)         # assumed centre-of-pressure offset
    drag_coefficient: float = 2.2            # plant/disturbances.py default (free-molecular flat plate)
    disturbance_step_s: float = 0.5          # assumed: environmental torques re-evaluated this often

    def __post_init__(self) -> None:
        for name in ("inertia_kg_m2", "initial_q_bi", "initial_rate_orc_deg_s", "initial_wheel_speed_rpm",
                     "residual_dipole_am2", "cp_offset_m"):
            v = getattr(self, name)
            if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                raise ValueError(f"spacecraft.{name}: {v!r}, expected finite numbers")
        if min(self.inertia_kg_m2) <= 0:
            raise ValueError(f"spacecraft.inertia_kg_m2: {self.inertia_kg_m2!r}, expected positive moments")
        if not 0.001 <= self.step_s <= 1.0:
            raise ValueError(f"spacecraft.step_s: {self.step_s!r}, expected 0.001 .. 1.0 s")
        if self.initial_attitude not in ("orc", "quaternion"):
            raise ValueError(f"spacecraft.initial_attitude: {self.initial_attitude!r}, expected 'orc' or 'quaternion'")


class SpacecraftNode:
    """Dynamics and environment of the plant; a node that sends no frames."""

    def __init__(self, params: SpacecraftParams, world: World, wheels: dict[str, WheelNode],
                 torquer: TorquerNode | None, truth: Truth, tick_s: float) -> None:
        self.name = "PLANT spacecraft"
        self.p = params
        self.world = world
        self.wheels = [wheels[a] for a in ("X", "Y", "Z")]
        self.torquer = torquer
        self.truth = truth
        self.tick_s = tick_s
        self.step_ticks = round(params.step_s / tick_s)
        if abs(self.step_ticks * tick_s - params.step_s) > 1e-9:
            raise ValueError(f"spacecraft.step_s {params.step_s} must be a whole number of {tick_s} s ticks")
        if torquer is not None and torquer.period_ticks % self.step_ticks:
            raise ValueError(f"spacecraft.step_s {params.step_s} must divide the torquer period")
        j = params.inertia_kg_m2
        self.inertia = ((j[0], 0.0, 0.0), (0.0, j[1], 0.0), (0.0, 0.0, j[2]))
        w0 = world.snapshot(0.0)
        q_bi, w_bi = self._initial_state(w0)
        rpm = 2 * math.pi / 60
        self.gyro = Gyrostat(GyrostatParameters(inertia_sbc_kgm2=self.inertia, step_s=params.step_s),
                             q_bi=q_bi, w_bi_sbc=w_bi,
                             wheel_speed_rad_s=[s * rpm for s in params.initial_wheel_speed_rpm])
        for wheel, speed in zip(self.wheels, self.gyro.wheel_speed_rad_s):
            if wheel.motor.seized and speed != 0:
                raise ValueError(f"spacecraft.initial_wheel_speed_rpm: wheel {wheel.axis} is seized "
                                 "(wheel.seized_axes) and cannot start spinning; expected 0")
            wheel.standalone = False
            wheel.motor.speed_rad_s = speed
        self._theta0 = [0.0, 0.0, 0.0]
        self._omega0 = [0.0, 0.0, 0.0]
        self._domega = [0.0, 0.0, 0.0]
        self._disturbance_ticks = self.step_ticks * max(1, round(params.disturbance_step_s / params.step_s))
        self._environment = (0.0, 0.0, 0.0)
        self.steps = 0

    def _initial_state(self, w0) -> tuple[tuple, list[float]]:
        a_oi = np.asarray(w0.dcm_eci_to_orc)
        if self.p.initial_attitude == "orc":
            q_bi = dcm_to_quat(a_oi.tolist())          # body = ORC
        else:
            q_bi = tuple(self.p.initial_q_bi)
        a_bi = np.array(quat_to_dcm(q_bi))
        # w_BI = w_BO + A_BO w_OI, with w_OI = [0, -w_o, 0] in ORC (REFERENCE.md "Frames")
        w_oi_orc = np.array([0.0, -w0.orbit_rate_rad_s, 0.0])
        w_bi = np.array(self.p.initial_rate_orc_deg_s) * DEG + a_bi @ a_oi.T @ w_oi_orc
        return q_bi, w_bi.tolist()

    def subscriptions(self):
        return {}

    def _external_torque(self, tick: int, ws, a_bi) -> list[float]:
        """Sum of the external torques (body frame, N m), plain floats (3-vectors: numpy is slower)."""
        p = self.p
        r_eci = ws.r_eci_m
        bx, by, bz = mat_vec(a_bi, (ws.b_eci_nt[0] * 1e-9, ws.b_eci_nt[1] * 1e-9, ws.b_eci_nt[2] * 1e-9))
        mx, my, mz = p.residual_dipole_am2
        if self.torquer is not None:
            cx, cy, cz = self.torquer.mean_dipole_sbc_am2(tick, self.step_ticks)
            mx, my, mz = mx + cx, my + cy, mz + cz
        tau = [my * bz - mz * by, mz * bx - mx * bz, mx * by - my * bx]
        if tick % self._disturbance_ticks == 0:
            self._environment = self._environment_torque(ws, a_bi, r_eci)
        env = self._environment
        return [float(tau[0] + env[0]), float(tau[1] + env[1]), float(tau[2] + env[2])]

    def _environment_torque(self, ws, a_bi, r_eci) -> tuple[float, float, float]:
        p = self.p
        terms = []
        if p.gravity_gradient:
            terms.append(dist.gravity_gradient_torque_sbc(mat_vec(a_bi, r_eci), self.inertia))
        if p.aerodynamic:
            v = ws.v_eci_m_s
            v_rel = (v[0] + EARTH_ROTATION_RAD_S * r_eci[1], v[1] - EARTH_ROTATION_RAD_S * r_eci[0], v[2])
            terms.append(dist.aerodynamic_torque_sbc(mat_vec(a_bi, v_rel), ws.density_kg_m3,
                                                     drag_coefficient=p.drag_coefficient,
                                                     cp_offset_sbc_m=p.cp_offset_m))
        if p.solar_pressure and ws.sunlit_fraction > 0:
            terms.append(dist.solar_radiation_torque_sbc(mat_vec(a_bi, ws.sun_eci), ws.sunlit_fraction,
                                                         cp_offset_sbc_m=p.cp_offset_m,
                                                         sun_distance_au=ws.sun_distance_m / AU_M))
        tau = [0.0, 0.0, 0.0]
        for t in terms:
            tau[0] += t[0]
            tau[1] += t[1]
            tau[2] += t[2]
        return float(tau[0]), float(tau[1]), float(tau[2])    # world vectors are numpy: keep floats

    def on_sync(self, tick: int, send) -> None:
        truth = self.truth
        phase = tick % self.step_ticks
        if phase == 0:
            self._publish_and_step(tick)
        elif self.torquer is not None and self.torquer.coils_on(tick):
            truth.coil_dipole_sbc_am2 = self.torquer.dipole_sbc_am2(tick)
        tau = phase * self.tick_s
        inv2dt = 0.5 / self.p.step_s
        for i, wheel in enumerate(self.wheels):
            wheel.motor.angle_rad = (self._theta0[i] + self._omega0[i] * tau + self._domega[i] * tau * tau * inv2dt) % (2 * math.pi)

    def _publish_and_step(self, tick: int) -> None:
        g, truth = self.gyro, self.truth
        t = tick * self.tick_s
        ws = self.world.snapshot(t)
        a_bi = quat_to_dcm(g.q_bi)
        truth.t_s, truth.world = t, ws
        truth.q_bi, truth.dcm_bi, truth.w_bi_sbc = np.array(g.q_bi), np.array(a_bi), np.array(g.w_bi_sbc)
        if self.torquer is not None:
            truth.coil_dipole_sbc_am2 = self.torquer.dipole_sbc_am2(tick)
        motor_torque = []
        for i, wheel in enumerate(self.wheels):
            wheel.motor.speed_rad_s = g.wheel_speed_rad_s[i]
            self._theta0[i] = g.wheel_angle_rad[i]
            self._omega0[i] = g.wheel_speed_rad_s[i]
            motor_torque.append(wheel.motor.torque_nm())
        g.step(motor_torque, self._external_torque(tick, ws, a_bi))
        self.steps += 1
        for i in range(3):
            self._domega[i] = g.wheel_speed_rad_s[i] - self._omega0[i]

    # --- truth helpers for tools ---------------------------------------------------------------
    def rate_orc_sbc(self) -> np.ndarray:
        """Body rate relative to ORC, body frame: w_BO = w_BI - A_BO [0, -w_o, 0] (REFERENCE.md)."""
        ws = self.truth.world
        a_bo = self.truth.dcm_bi @ np.asarray(ws.dcm_eci_to_orc).T
        return self.truth.w_bi_sbc - a_bo @ np.array([0.0, -ws.orbit_rate_rad_s, 0.0])

    def q_bo(self) -> tuple:
        """Attitude relative to ORC (scalar last): q_bo = q_bi (x) q_io."""
        q_oi = dcm_to_quat(np.asarray(self.truth.world.dcm_eci_to_orc).tolist())
        return quat_multiply(self.truth.q_bi, (-q_oi[0], -q_oi[1], -q_oi[2], q_oi[3]))
