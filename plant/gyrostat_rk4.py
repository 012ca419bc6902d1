"""The RK4 steps of a gyrostat's state (plant/dynamics.py has the equations and their sources).

Three steps, each advancing ``g``'s ``q_bi``, ``w_bi_sbc``, ``wheel_speed_rad_s``, ``wheel_angle_rad``
and ``t_s`` by ``h`` seconds under motor torques ``tau_m`` (N m, on the rotors, held) and an external
torque ``tau_e`` (N m, body frame, held) plus ``fn(t, q, w)`` at each stage when given:

* :func:`step_free`: classical RK4 in ``(w, q)`` with the rotors' axial momenta exact (linear in time
  under held torques), unrolled on plain floats; the C twin (plant/c/gyrostat.c) is its copy, bit for bit;
* :func:`step_forced`: one RK4 sub-step in ``(w, q, h, theta)`` with the wheel forcing (imbalance,
  ripple) evaluated at each stage (the resolved forcing of plant/dynamics.py);
* :func:`step_body_held`: a test stand, only the rotors move, ``Iw dOmega/dt = tau``.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Callable, Protocol, Sequence

from plant.quaternion import Quat, Vec3, mat_vec, quat_normalise
from plant.wheel_disturbances import WheelDisturbanceConfig, dynamic_imbalance_torque_sbc, static_imbalance_torque_sbc

if TYPE_CHECKING:
    from plant.gyrostat_coefficients import GyrostatCoefficients

#: ``fn(t_s, q_bi, w_bi_sbc) -> torque_ext_sbc_nm``, evaluated at each RK4 stage.
TorqueFn = Callable[[float, Quat, Vec3], Sequence[float]]


class GyrostatState(Protocol):
    """What a step reads and advances of a gyrostat (plant/dynamics.py ``Gyrostat``): time (s),
    attitude ``q_bi``, body rate (rad/s, body frame), rotor speeds relative to the body (rad/s) and
    rotor angles (rad)."""

    t_s: float
    q_bi: list[float]
    w_bi_sbc: list[float]
    wheel_speed_rad_s: list[float]
    wheel_angle_rad: list[float]

    def wheel_axial_momentum_nms(self) -> Vec3: ...


def step_free(g: GyrostatState, coef: GyrostatCoefficients, tau_m: Sequence[float], tau_e: Sequence[float],
              h: float, fn: TorqueFn | None) -> None:
    """One RK4 step in (w, q) with exact rotor momenta; no imbalance forcing. The truth's
    equations: the OBC's estimator has its own model (flightsw/adcs/estimation/rigid_body_model.py) on purpose."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = coef.jeff_flat
    k00, k01, k02, k10, k11, k12, k20, k21, k22 = coef.kinv_flat
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = coef.axes_flat
    i0, i1, i2 = coef.iw
    wx, wy, wz = g.w_bi_sbc
    qx, qy, qz, qw = g.q_bi
    o0, o1, o2 = g.wheel_speed_rad_s
    t0, t1, t2 = tau_m
    # rotor absolute axial momenta at the step start (exact under held motor torque)
    h0 = i0 * (o0 + a00 * wx + a01 * wy + a02 * wz)
    h1 = i1 * (o1 + a10 * wx + a11 * wy + a12 * wz)
    h2 = i2 * (o2 + a20 * wx + a21 * wy + a22 * wz)
    # body-frame wheel momentum A h and motor torque A tau
    hbx = a00 * h0 + a10 * h1 + a20 * h2
    hby = a01 * h0 + a11 * h1 + a21 * h2
    hbz = a02 * h0 + a12 * h1 + a22 * h2
    tbx = a00 * t0 + a10 * t1 + a20 * t2
    tby = a01 * t0 + a11 * t1 + a21 * t2
    tbz = a02 * t0 + a12 * t1 + a22 * t2
    cx = tau_e[0] - tbx
    cy = tau_e[1] - tby
    cz = tau_e[2] - tbz
    hh = 0.5 * h
    t = g.t_s

    def f(wx: float, wy: float, wz: float, qx: float, qy: float, qz: float, qw: float,
          hx: float, hy: float, hz: float, tt: float):
        if fn is None:
            ex, ey, ez = cx, cy, cz
        else:
            e = fn(tt, (qx, qy, qz, qw), (wx, wy, wz))
            ex, ey, ez = cx + e[0], cy + e[1], cz + e[2]
        lx = j00 * wx + j01 * wy + j02 * wz + hx
        ly = j10 * wx + j11 * wy + j12 * wz + hy
        lz = j20 * wx + j21 * wy + j22 * wz + hz
        rx = ex - (wy * lz - wz * ly)
        ry = ey - (wz * lx - wx * lz)
        rz = ez - (wx * ly - wy * lx)
        return (k00 * rx + k01 * ry + k02 * rz,
                k10 * rx + k11 * ry + k12 * rz,
                k20 * rx + k21 * ry + k22 * rz,
                0.5 * (wz * qy - wy * qz + qw * wx),
                0.5 * (wx * qz - wz * qx + qw * wy),
                0.5 * (wy * qx - wx * qy + qw * wz),
                -0.5 * (wx * qx + wy * qy + wz * qz))

    # stage 1
    a1, b1, c1, d1, e1, f1, g1 = f(wx, wy, wz, qx, qy, qz, qw, hbx, hby, hbz, t)
    hmx, hmy, hmz = hbx + hh * tbx, hby + hh * tby, hbz + hh * tbz
    w2x, w2y, w2z = wx + hh * a1, wy + hh * b1, wz + hh * c1
    a2, b2, c2, d2, e2, f2, g2 = f(w2x, w2y, w2z, qx + hh * d1, qy + hh * e1, qz + hh * f1,
                                   qw + hh * g1, hmx, hmy, hmz, t + hh)
    w3x, w3y, w3z = wx + hh * a2, wy + hh * b2, wz + hh * c2
    a3, b3, c3, d3, e3, f3, g3 = f(w3x, w3y, w3z, qx + hh * d2, qy + hh * e2, qz + hh * f2,
                                   qw + hh * g2, hmx, hmy, hmz, t + hh)
    w4x, w4y, w4z = wx + h * a3, wy + h * b3, wz + h * c3
    a4, b4, c4, d4, e4, f4, g4 = f(w4x, w4y, w4z, qx + h * d3, qy + h * e3, qz + h * f3,
                                   qw + h * g3, hbx + h * tbx, hby + h * tby, hbz + h * tbz,
                                   t + h)
    h6 = h / 6.0
    nwx = wx + h6 * (a1 + 2.0 * (a2 + a3) + a4)
    nwy = wy + h6 * (b1 + 2.0 * (b2 + b3) + b4)
    nwz = wz + h6 * (c1 + 2.0 * (c2 + c3) + c4)
    qx += h6 * (d1 + 2.0 * (d2 + d3) + d4)
    qy += h6 * (e1 + 2.0 * (e2 + e3) + e4)
    qz += h6 * (f1 + 2.0 * (f2 + f3) + f4)
    qw += h6 * (g1 + 2.0 * (g2 + g3) + g4)
    inv = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    g.q_bi = [qx * inv, qy * inv, qz * inv, qw * inv]
    g.w_bi_sbc = [nwx, nwy, nwz]
    # integral of w over the step by the same RK4 weights (the wheel-angle quadrature)
    sx = h6 * (wx + 2.0 * (w2x + w3x) + w4x)
    sy = h6 * (wy + 2.0 * (w2y + w3y) + w4y)
    sz = h6 * (wz + 2.0 * (w2z + w3z) + w4z)
    h0n, h1n, h2n = h0 + h * t0, h1 + h * t1, h2 + h * t2
    g.wheel_speed_rad_s = [h0n / i0 - (a00 * nwx + a01 * nwy + a02 * nwz),
                              h1n / i1 - (a10 * nwx + a11 * nwy + a12 * nwz),
                              h2n / i2 - (a20 * nwx + a21 * nwy + a22 * nwz)]
    th = g.wheel_angle_rad
    hh2 = h * hh
    g.wheel_angle_rad = [
        (th[0] + (h * h0 + hh2 * t0) / i0 - (a00 * sx + a01 * sy + a02 * sz)) % math.tau,
        (th[1] + (h * h1 + hh2 * t1) / i1 - (a10 * sx + a11 * sy + a12 * sz)) % math.tau,
        (th[2] + (h * h2 + hh2 * t2) / i2 - (a20 * sx + a21 * sy + a22 * sz)) % math.tau]
    g.t_s = t + h


def step_forced(g: GyrostatState, coef: GyrostatCoefficients, cfg: WheelDisturbanceConfig, tau_m: Sequence[float],
                tau_e: Sequence[float], h: float, fn: TorqueFn | None) -> None:
    """One RK4 sub-step in (w, q, h, theta) with imbalance and ripple forcing per stage."""
    jeff, kinv, axes, iw = coef.jeff, coef.kinv, coef.axes, coef.iw
    basis, pos = coef.basis, coef.pos
    use_s, use_d, use_r = (cfg.static_imbalance_enabled, cfg.dynamic_imbalance_enabled,
                           cfg.torque_ripple_enabled)
    amp = [cfg.ripple_amplitude_nm(x) for x in tau_m]
    w = g.w_bi_sbc
    y0 = list(w) + list(g.q_bi) + list(g.wheel_axial_momentum_nms()) \
        + list(g.wheel_angle_rad)
    t0 = g.t_s

    def f(y: list[float], tt: float) -> list[float]:
        wx, wy, wz, qx, qy, qz, qw = y[0:7]
        ha = y[7:10]
        theta = y[10:13]
        ex, ey, ez = tau_e[0], tau_e[1], tau_e[2]
        if fn is not None:
            e = fn(tt, (qx, qy, qz, qw), (wx, wy, wz))
            ex, ey, ez = ex + e[0], ey + e[1], ez + e[2]
        hb = [0.0, 0.0, 0.0]
        dha = [0.0, 0.0, 0.0]
        om = [0.0, 0.0, 0.0]
        for i in range(3):
            a = axes[i]
            om[i] = ha[i] / iw[i] - (a[0] * wx + a[1] * wy + a[2] * wz)
            tau = tau_m[i]
            if use_r:
                tau += amp[i] * math.sin(cfg.motor_poles * theta[i] + cfg.ripple_phase_rad[i])
            dha[i] = tau
            u, v = basis[i]
            if use_s:
                d = static_imbalance_torque_sbc(cfg.static_imbalance_kgm, om[i], theta[i],
                                                u, v, pos[i])
                ex, ey, ez = ex + d[0], ey + d[1], ez + d[2]
            if use_d:
                d = dynamic_imbalance_torque_sbc(cfg.dynamic_imbalance_kgm2, om[i], theta[i],
                                                 u, v, cfg.dynamic_phase_rad[i])
                ex, ey, ez = ex + d[0], ey + d[1], ez + d[2]
            ex -= a[0] * tau
            ey -= a[1] * tau
            ez -= a[2] * tau
            hb[0] += a[0] * ha[i]
            hb[1] += a[1] * ha[i]
            hb[2] += a[2] * ha[i]
        lx, ly, lz = mat_vec(jeff, (wx, wy, wz))
        lx, ly, lz = lx + hb[0], ly + hb[1], lz + hb[2]
        r = (ex - (wy * lz - wz * ly), ey - (wz * lx - wx * lz), ez - (wx * ly - wy * lx))
        dw = mat_vec(kinv, r)
        return [dw[0], dw[1], dw[2],
                0.5 * (wz * qy - wy * qz + qw * wx),
                0.5 * (wx * qz - wz * qx + qw * wy),
                0.5 * (wy * qx - wx * qy + qw * wz),
                -0.5 * (wx * qx + wy * qy + wz * qz),
                dha[0], dha[1], dha[2], om[0], om[1], om[2]]

    hh = 0.5 * h
    k1 = f(y0, t0)
    k2 = f([a + hh * b for a, b in zip(y0, k1)], t0 + hh)
    k3 = f([a + hh * b for a, b in zip(y0, k2)], t0 + hh)
    k4 = f([a + h * b for a, b in zip(y0, k3)], t0 + h)
    h6 = h / 6.0
    y = [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(y0, k1, k2, k3, k4)]
    wx, wy, wz = y[0:3]
    g.w_bi_sbc = [wx, wy, wz]
    g.q_bi = list(quat_normalise(y[3:7]))
    g.wheel_speed_rad_s = [y[7 + i] / iw[i] - (axes[i][0] * wx + axes[i][1] * wy
                                                   + axes[i][2] * wz) for i in range(3)]
    g.wheel_angle_rad = [a % math.tau for a in y[10:13]]
    g.t_s = t0 + h


def step_body_held(g: GyrostatState, coef: GyrostatCoefficients, tau_m: Sequence[float], h: float) -> None:
    """Test stand: the body held (``w = 0``), ``Iw dOmega/dt = tau`` with ``tau`` held over ``h``."""
    for i in range(3):
        om0 = g.wheel_speed_rad_s[i]
        acc = float(tau_m[i]) / coef.iw[i]
        g.wheel_speed_rad_s[i] = om0 + acc * h
        g.wheel_angle_rad[i] = (g.wheel_angle_rad[i] + om0 * h + 0.5 * acc * h * h) % math.tau
    g.t_s += h


__all__ = ["step_free", "step_forced", "step_body_held"]
