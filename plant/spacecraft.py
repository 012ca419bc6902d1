"""The spacecraft: rigid body with three wheels and torquer coils in its orbit environment.

``SpacecraftNode`` runs first on every SYNC of the plant host. At each dynamics step boundary
(a tick that is a multiple of ``step_s``) it publishes the state at that time in ``Truth`` (so
the device emulators that sample on that tick see it), then advances the gyrostat
(plant/dynamics.py) to the next boundary with inputs held over the step:

    wheel motor torques  tau_i = WheelMotor.torque_nm(Omega_i, dt)   (plant/devices/wheel.py)
    external torque      m_coils x B + GG + aero + SRP + m_res x B    (plant/disturbances.py)
    wheel forcing        static and dynamic imbalance, torque ripple   (plant/wheel_disturbances.py,
                         [wheel_disturbances]; step-mean in the gyrostat unless resolved)

The gyrostat is the one owner of the rotor state: it is built with the scenario's [wheel]
rotor_inertia_kg_m2, and the wheel nodes read their encoder angle from it
(``Gyrostat.wheel_angle_at``: the Hermite interpolation inside a step, for the 5 ms frames).

Mass properties: ``inertia_kg_m2`` (the moments) and ``inertia_products_kg_m2`` (the products,
``Ixy = int x y dm``; the tensor's off-diagonals are their negatives, :meth:`SpacecraftParams.inertia_tensor`)
give the full tensor ``J`` the gyrostat's Euler equation and the gravity gradient use (Markley &
Crassidis 2014, Ch. 3: ``J dw/dt = tau - w x (J w + h)`` holds in any body axes, principal or not).
It is checked for a rigid body: positive definite, each principal moment at most the sum of the
other two. This is the plant's truth only: the flight software has its own inertia parameter
(tools/composition/flight_system.py, the diagonal ``AdcsConfig.inertia_kgm2``), so products of inertia, or
moments dispersed in a Monte Carlo run, are a model mismatch the flight software must cope with, by
design (as in flight, where the mass properties are known to a few per cent).

``m_coils`` is the mean coil dipole over the step (coils switch on the 10 ms grid; a step of
50 ms sees the exact on-fraction), B, r, v, sun and density come from the world snapshot at the
step start (plant/world). The environmental torques (GG, aero, SRP: about 1e-7 N m, changing on
the orbit and attitude time scales) are re-evaluated every ``disturbance_step_s`` and held between. The wheel duty commanded by PWM frames takes
effect at the next step boundary (at most one step late). ``active_disturbances()`` names what
acts on the spacecraft with its key magnitudes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bus.checks import is_finite_real
from bus.contract import TICK_S
from plant import disturbances as dist
from plant.devices.torquer import TorquerNode
from plant.devices.wheel import COUNTS_PER_RAD, ENCODER_COUNTS, PWM_FULL_SCALE, WheelNode
from plant.dynamics import Gyrostat, GyrostatParameters, wheel_positions_sbc_m
from plant.quaternion import dcm_to_quat, mat_vec, quat_multiply, quat_to_dcm
from plant.wheel_disturbances import WheelDisturbanceConfig
from plant.truth import Truth
from plant.world.environment import World

EARTH_ROTATION_RAD_S = 7.2921150e-5      # IERS conventions, mean angular velocity of the Earth
DEG = math.pi / 180.0
AU_M = 1.495978707e11                    # IAU 2012 astronomical unit


@dataclass(frozen=True)
class SpacecraftParams:
    inertia_kg_m2: tuple[float, float, float] = (0.40, 0.45, 0.30)   # docs/reference.md (Izz derived, Ixx, Iyy assumed)
    # products of inertia [Ixy, Ixz, Iyz] = [int x y dm, int x z dm, int y z dm] about the centre of
    # mass in body axes, kg m^2: the tensor's off-diagonal elements are their negatives (inertia_tensor)
    inertia_products_kg_m2: tuple[float, float, float] = (0.0, 0.0, 0.0)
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
    resolve_wheel_forcing: bool = False      # wheel forcing per 0.4 rad sub-step (jitter study) or step mean

    def __post_init__(self) -> None:
        for name in ("inertia_kg_m2", "inertia_products_kg_m2", "initial_q_bi", "initial_rate_orc_deg_s", "initial_wheel_speed_rpm",
                     "residual_dipole_am2", "cp_offset_m"):
            v = getattr(self, name)
            if not all(is_finite_real(x) for x in v):
                raise ValueError(f"spacecraft.{name}: {v!r}, expected finite numbers")
        if min(self.inertia_kg_m2) <= 0:
            raise ValueError(f"spacecraft.inertia_kg_m2: {self.inertia_kg_m2!r}, expected positive moments")
        check_rigid_body_inertia(self.inertia_tensor())
        if not 0.001 <= self.step_s <= 1.0:
            raise ValueError(f"spacecraft.step_s: {self.step_s!r}, expected 0.001 .. 1.0 s")
        if self.initial_attitude not in ("orc", "quaternion"):
            raise ValueError(f"spacecraft.initial_attitude: {self.initial_attitude!r}, expected 'orc' or 'quaternion'")


    def inertia_tensor(self) -> tuple[tuple[float, float, float], ...]:
        """The body's inertia tensor about its centre of mass, body axes, kg m^2.

        ``J = int (|r|^2 I - r r^T) dm`` (Markley & Crassidis 2014, Ch. 3; Wertz 1978, Ch. 16), so with
        the moments ``Ixx = int (y^2 + z^2) dm`` ... and the products ``Ixy = int x y dm`` ...::

            J = [[ Ixx, -Ixy, -Ixz],
                 [-Ixy,  Iyy, -Iyz],
                 [-Ixz, -Iyz,  Izz]]

        A CAD report that lists the tensor's own off-diagonal elements gives the products' negatives.
        """
        (ixx, iyy, izz), (ixy, ixz, iyz) = self.inertia_kg_m2, self.inertia_products_kg_m2
        return ((ixx, 0.0 - ixy, 0.0 - ixz), (0.0 - ixy, iyy, 0.0 - iyz), (0.0 - ixz, 0.0 - iyz, izz))   # 0.0 - x: no -0.0

    def principal_moments_kg_m2(self) -> tuple[float, float, float]:
        """Eigenvalues of :meth:`inertia_tensor`, ascending, kg m^2."""
        return tuple(float(x) for x in np.linalg.eigvalsh(np.array(self.inertia_tensor())))  # type: ignore[return-value]


def check_rigid_body_inertia(tensor) -> None:
    """ValueError unless ``tensor``'s principal moments are those of a rigid body.

    Positive definite, and each principal moment at most the sum of the other two (``I1 = int
    (y^2 + z^2) dm <= I2 + I3 = int (x^2 + y^2 + 2 z^2) dm``; equality only for a flat body).
    """
    moments = sorted(float(x) for x in np.linalg.eigvalsh(np.array(tensor, dtype=float)))
    text = ", ".join(f"{m:.6g}" for m in moments)
    if moments[0] <= 0.0:
        raise ValueError(f"spacecraft.inertia_kg_m2 with inertia_products_kg_m2: principal moments {text} kg m^2, "
                         "expected a positive definite tensor (the products are too large for the moments)")
    if moments[2] > (moments[0] + moments[1]) * (1.0 + 1e-12):
        raise ValueError(f"spacecraft.inertia_kg_m2 with inertia_products_kg_m2: principal moments {text} kg m^2, "
                         "expected each at most the sum of the other two (the triangle inequality of a rigid body)")


class SpacecraftNode:
    """Dynamics and environment of the plant; a node that sends no frames."""

    def __init__(self, params: SpacecraftParams, world: World, wheels: dict[str, WheelNode],
                 torquer: TorquerNode | None, truth: Truth,
                 wheel_disturbances: WheelDisturbanceConfig | None = None, compiled: bool | None = None) -> None:
        """``wheel_disturbances``: the [wheel_disturbances] section (None: all off). The rotor
        inertias come from the wheels' parameters ([wheel] rotor_inertia_kg_m2). ``compiled``: the
        gyrostat's C twin (``Gyrostat(compiled=...)``: False the Python step, None the C one where built)."""
        self.name = "PLANT spacecraft"
        self.p = params
        self.world = world
        self.wheels = [wheels[a] for a in ("X", "Y", "Z")]
        self.torquer = torquer
        self.truth = truth
        self.step_ticks = round(params.step_s / TICK_S)
        if abs(self.step_ticks * TICK_S - params.step_s) > 1e-9:
            raise ValueError(f"spacecraft.step_s {params.step_s} must be a whole number of {TICK_S} s ticks")
        if torquer is not None and torquer.period_ticks % self.step_ticks:
            raise ValueError(f"spacecraft.step_s {params.step_s} must divide the torquer period")
        self.inertia = params.inertia_tensor()      # the plant's truth; the flight keeps its own model
        w0 = world.snapshot(0.0)
        q_bi, w_bi = self._initial_state(w0)
        rpm = 2 * math.pi / 60
        self.wheel_disturbances = wheel_disturbances or WheelDisturbanceConfig()
        self.gyro = Gyrostat(GyrostatParameters(
            inertia_sbc_kgm2=self.inertia, step_s=params.step_s,
            wheel_inertia_kgm2=tuple(w.motor.p.rotor_inertia_kg_m2 for w in self.wheels),
            wheel_positions_sbc_m=wheel_positions_sbc_m(self.wheel_disturbances.lever_arm_m),
            wheel_disturbances=self.wheel_disturbances, resolve_wheel_forcing=params.resolve_wheel_forcing),
            q_bi=q_bi, w_bi_sbc=w_bi, wheel_speed_rad_s=[s * rpm for s in params.initial_wheel_speed_rpm],
            compiled=compiled)
        for wheel, speed in zip(self.wheels, self.gyro.wheel_speed_rad_s):
            if wheel.motor.seized and speed != 0:
                raise ValueError(f"spacecraft.initial_wheel_speed_rpm: wheel {wheel.axis} is seized "
                                 "(wheel.seized_axes) and cannot start spinning; expected 0")
            wheel.attach(self.gyro)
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
        # w_BI = w_BO + A_BO w_OI, with w_OI = [0, -w_o, 0] in ORC (docs/reference.md "Frames")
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
        if tick % self.step_ticks == 0:
            self._publish_and_step(tick)
        elif self.torquer is not None and self.torquer.coils_on(tick):
            self.truth.coil_dipole_sbc_am2 = self.torquer.dipole_sbc_am2(tick)

    def _publish_and_step(self, tick: int) -> None:
        g, truth = self.gyro, self.truth
        t = tick * TICK_S
        ws = self.world.snapshot(t)
        a_bi = quat_to_dcm(g.q_bi)
        truth.t_s, truth.world = t, ws
        truth.q_bi, truth.dcm_bi, truth.w_bi_sbc = np.array(g.q_bi), np.array(a_bi), np.array(g.w_bi_sbc)
        if self.torquer is not None:
            truth.coil_dipole_sbc_am2 = self.torquer.dipole_sbc_am2(tick)
        dt = self.p.step_s
        motor_torque = [wheel.motor.torque_nm(g.wheel_speed_rad_s[i], dt) for i, wheel in enumerate(self.wheels)]
        g.step(motor_torque, self._external_torque(tick, ws, a_bi))
        self.steps += 1

    def active_disturbances(self) -> dict[str, dict[str, Any]]:
        """The disturbances acting on the spacecraft, by name, with their key magnitudes (SI).

        Environmental: gravity gradient (peak ``3 mu/r^3 max|Ii - Ij|/2`` at the start radius),
        aerodynamic drag and solar radiation pressure (facet model, centre-of-pressure offset),
        residual dipole (``|m|``, and ``|m| |B|`` at the start); wheel: static and dynamic
        imbalance (torque amplitude at 4000 rpm, docs/reference.md's worst case), torque ripple;
        quantisers the plant emulates: the 12-bit encoder and the 10-bit PWM duty. The 0.5 rpm
        speed-command resolution is the RW_CMD SPEED signal's LSB (bus/adcs.dbc), applied where
        speeds are commanded (the flight side), so it is not a plant entry.
        """
        p, cfg = self.p, self.wheel_disturbances
        w0 = self.world.snapshot(0.0)
        r = float(np.linalg.norm(w0.r_eci_m))
        j = p.inertia_kg_m2
        out: dict[str, dict[str, Any]] = {}
        if p.gravity_gradient:
            pm = j if not any(p.inertia_products_kg_m2) else p.principal_moments_kg_m2()
            spread = max(pm) - min(pm)
            out["gravity_gradient"] = {"inertia_kg_m2": list(j),
                                       "peak_torque_nm": 1.5 * dist.MU_EARTH_M3_S2 / r ** 3 * spread}
            if any(p.inertia_products_kg_m2):
                out["gravity_gradient"]["inertia_products_kg_m2"] = list(p.inertia_products_kg_m2)
        if p.aerodynamic:
            out["aerodynamic_drag"] = {"drag_coefficient": p.drag_coefficient, "cp_offset_m": list(p.cp_offset_m)}
        if p.solar_pressure:
            out["solar_radiation_pressure"] = {"pressure_1au_n_m2": dist.SOLAR_PRESSURE_1AU_N_M2,
                                               "specular": dist.SPECULAR_REFLECTIVITY,
                                               "diffuse": dist.DIFFUSE_REFLECTIVITY, "cp_offset_m": list(p.cp_offset_m)}
        m = float(np.linalg.norm(p.residual_dipole_am2))
        if m > 0.0:
            b = float(np.linalg.norm(w0.b_eci_nt)) * 1e-9
            out["residual_dipole"] = {"dipole_am2": list(p.residual_dipole_am2), "magnitude_am2": m,
                                      "torque_at_start_nm": m * b}
        om = 4000 * 2 * math.pi / 60
        forcing = "resolved" if p.resolve_wheel_forcing else "step_mean"
        if cfg.static_imbalance_enabled:
            out["wheel_static_imbalance"] = {"us_kg_m": cfg.static_imbalance_kgm, "lever_arm_m": cfg.lever_arm_m,
                                             "torque_at_4000rpm_nm": cfg.lever_arm_m * cfg.static_imbalance_kgm * om * om,
                                             "forcing": forcing}
        if cfg.dynamic_imbalance_enabled:
            out["wheel_dynamic_imbalance"] = {"ud_kg_m2": cfg.dynamic_imbalance_kgm2,
                                              "torque_at_4000rpm_nm": cfg.dynamic_imbalance_kgm2 * om * om,
                                              "forcing": forcing}
        if cfg.torque_ripple_enabled:
            out["wheel_torque_ripple"] = {"fraction": cfg.ripple_fraction, "poles": cfg.motor_poles,
                                          "amplitude": ("fraction x |motor torque|" if cfg.ripple_scales_with_torque
                                                        else "fraction x max_torque_nm"),
                                          "max_torque_nm": cfg.max_torque_nm, "forcing": forcing}
        out["encoder_quantisation"] = {"counts_per_rev": ENCODER_COUNTS,
                                       "speed_quantum_rad_s_per_5ms": 1.0 / COUNTS_PER_RAD / TICK_S}
        out["pwm_quantisation"] = {"levels_per_sign": PWM_FULL_SCALE}
        return out

    # --- truth helpers for tools ---------------------------------------------------------------
    def rate_orc_sbc(self) -> np.ndarray:
        """Body rate relative to ORC, body frame: w_BO = w_BI - A_BO [0, -w_o, 0] (docs/reference.md)."""
        ws = self.truth.world
        a_bo = self.truth.dcm_bi @ np.asarray(ws.dcm_eci_to_orc).T
        return self.truth.w_bi_sbc - a_bo @ np.array([0.0, -ws.orbit_rate_rad_s, 0.0])

    def q_bo(self) -> tuple:
        """Attitude relative to ORC (scalar last): q_bo = q_bi (x) q_io."""
        q_oi = dcm_to_quat(np.asarray(self.truth.world.dcm_eci_to_orc).tolist())
        return quat_multiply(self.truth.q_bi, (-q_oi[0], -q_oi[1], -q_oi[2], q_oi[3]))
