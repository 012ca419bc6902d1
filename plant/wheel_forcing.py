"""The wheel forcing in a gyrostat step: how many sub-steps resolve it, or its step mean.

The two ways of plant/dynamics.py (its docstring has the reasoning and the sources):

* resolved: :func:`resolved_substeps` splits a step so that one sub-step covers at most
  ``max_angle_rad`` of the fastest wheel's forcing phase (its angle, or ``p`` times it with ripple),
  the angle taken at its largest over the step, ``|Omega| + |tau| h / Iw`` times ``h``;
* step mean: :func:`step_mean_forcing` holds each forcing term over the step at its exact mean for a
  linear phase advance, ``sinc(D/2) F(phi0 + D/2)`` (:func:`plant.wheel_disturbances.rotating_mean_factor`).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

from plant.wheel_disturbances import (
    WheelDisturbanceConfig,
    dynamic_imbalance_torque_sbc,
    rotating_mean_factor,
    static_imbalance_torque_sbc,
)

if TYPE_CHECKING:
    from plant.gyrostat_coefficients import GyrostatCoefficients


def resolved_substeps(cfg: WheelDisturbanceConfig, max_angle_rad: float, iw: Sequence[float],
                      wheel_speed_rad_s: Sequence[float], motor_torque_nm: Sequence[float], dt_s: float) -> int:
    """RK4 sub-steps of a ``dt_s`` step with the forcing resolved: at least 1."""
    mult = cfg.motor_poles if cfg.torque_ripple_enabled and cfg.motor_poles > 1 else 1
    top = 0.0
    for om, tau, i in zip(wheel_speed_rad_s, motor_torque_nm, iw):
        top = max(top, abs(om) + abs(tau) * dt_s / i)
    phase = mult * top * dt_s
    return max(1, math.ceil(phase / max_angle_rad - 1e-12))


def step_mean_forcing(cfg: WheelDisturbanceConfig, coef: GyrostatCoefficients, wheel_speed_rad_s: Sequence[float],
                      wheel_angle_rad: Sequence[float], motor_torque_nm: Sequence[float],
                      torque_ext_sbc_nm: Sequence[float], h: float) -> tuple[list[float], list[float]]:
    """Motor and external torques with the wheel forcing added at its step mean, N m.

    Per wheel, with the held motor torque: ``Omega_mid = Omega0 + tau h / (2 Iw)``, phase
    advance ``D = Omega_mid h``, mid phase ``theta_mid = theta0 + D/2``; static and dynamic
    imbalance torques at ``(Omega_mid, theta_mid)`` times ``sinc(D/2)`` join the external
    torque, ripple ``A sin(p theta_mid + phi) sinc(p D/2)`` joins the motor torque (the rotor
    gets it, the body its reaction).  ``A`` is :meth:`WheelDisturbanceConfig.ripple_amplitude_nm`.
    """
    ex, ey, ez = (float(x) for x in torque_ext_sbc_nm)
    tau_m = [float(x) for x in motor_torque_nm]
    for i in range(3):
        om_mid = wheel_speed_rad_s[i] + 0.5 * tau_m[i] * h / coef.iw[i]
        adv = om_mid * h
        th_mid = wheel_angle_rad[i] + 0.5 * adv
        u, v = coef.basis[i]
        f = rotating_mean_factor(adv)
        if cfg.static_imbalance_enabled:
            d = static_imbalance_torque_sbc(cfg.static_imbalance_kgm, om_mid, th_mid, u, v, coef.pos[i])
            ex, ey, ez = ex + f * d[0], ey + f * d[1], ez + f * d[2]
        if cfg.dynamic_imbalance_enabled:
            d = dynamic_imbalance_torque_sbc(cfg.dynamic_imbalance_kgm2, om_mid, th_mid, u, v,
                                             cfg.dynamic_phase_rad[i])
            ex, ey, ez = ex + f * d[0], ey + f * d[1], ez + f * d[2]
        if cfg.torque_ripple_enabled:
            pa = cfg.motor_poles * th_mid + cfg.ripple_phase_rad[i]
            tau_m[i] += (cfg.ripple_amplitude_nm(motor_torque_nm[i]) * math.sin(pa)
                         * rotating_mean_factor(cfg.motor_poles * adv))
    return tau_m, [ex, ey, ez]


__all__ = ["resolved_substeps", "step_mean_forcing"]
