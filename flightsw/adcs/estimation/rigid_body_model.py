"""The estimator's own rigid-body model (flightsw/adcs/estimation/ekf.py gives the equations):
the cached forms of the inertia ``J`` and one RK4 step of ``(q, w)`` under Euler's equation of a
gyrostat with held wheel momentum and torque.

Kept apart from the truth's model (plant/dynamics.py) on purpose: flightsw never imports plant, and
the estimator must not share the plant's code or its errors, even where the two read alike."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat


@dataclass
class InertiaForms:
    """An inertia ``j`` (kg m^2) in the forms the filter uses: its inverse, both flat row-major
    (for :func:`rk4_step`), its smallest principal moment, and the two diagonals when it is diagonal.
    The default is "no inertia yet" (a NaN ``j`` that no given inertia equals)."""
    j: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    jinv: np.ndarray = field(default_factory=lambda: np.eye(3))
    jf: tuple = ()
    kf: tuple = ()
    jmin: float = 1.0
    diag: tuple | None = None       # (diag J, diag J^-1) when J is diagonal


def inertia_forms(j: np.ndarray, name: str) -> InertiaForms:
    """The cached forms of a symmetric positive definite inertia ``j`` (ValueError naming ``name``).
    A diagonal ``j`` (the flight's) skips LAPACK: its eigenvalues are the diagonal and its inverse
    is ``1 / J_ii``, the very numbers LAPACK returns for it."""
    jl = j.tolist()
    (a, b, c), (d, e, f), (g, h, i) = jl
    if b == c == d == f == g == h == 0.0:
        if not min(a, e, i) > 0.0:
            raise ValueError(f"{name} must be positive definite")
        inv = (1.0 / a, 1.0 / e, 1.0 / i)
        jinv = np.diag(inv)
        return InertiaForms(j.copy(), jinv, tuple(j.ravel().tolist()), tuple(jinv.ravel().tolist()), min(a, e, i),
                        ((a, e, i), inv))
    if np.max(np.abs(j - j.T)) > 1e-9 * float(np.max(np.abs(j))):
        raise ValueError(f"{name} must be symmetric")
    jmin = float(np.linalg.eigvalsh(j)[0])
    if jmin <= 0.0:
        raise ValueError(f"{name} must be positive definite")
    jinv = np.linalg.inv(j)
    return InertiaForms(j.copy(), jinv, tuple(j.ravel().tolist()), tuple(jinv.ravel().tolist()), jmin)


def rk4_step(q: Sequence[float], w: Sequence[float], h: float, jf: Sequence[float],
             kf: Sequence[float], hw: Sequence[float], n: Sequence[float]):
    """One RK4 step of (q, w) with held ``h_w`` and torque ``n`` (N m), on floats (numpy's per-call
    cost dominates at this size).  ``jf``, ``kf``: J and J^-1 row-major.  Returns ``q`` (normalised), ``w``."""
    hx, hy, hz = hw
    nx, ny, nz = n

    # The flight's own model, apart from the truth's in plant/dynamics.py on purpose (module docstring).
    def f(wx, wy, wz, qx, qy, qz, qw):          # J dw/dt = N - w x (J w + h_w), dq/dt = 1/2 [w; 0] (x) q
        w = (wx, wy, wz)
        jw = quat.mat_vec_f(jf, w)
        c = quat.cross_f(w, (jw[0] + hx, jw[1] + hy, jw[2] + hz))
        dw = quat.mat_vec_f(kf, (nx - c[0], ny - c[1], nz - c[2]))
        return (dw[0], dw[1], dw[2],
                0.5 * (wz * qy - wy * qz + qw * wx),
                0.5 * (wx * qz - wz * qx + qw * wy),
                0.5 * (wy * qx - wx * qy + qw * wz),
                -0.5 * (wx * qx + wy * qy + wz * qz))

    y0 = (w[0], w[1], w[2], q[0], q[1], q[2], q[3])
    k1 = f(*y0)
    hh = 0.5 * h
    k2 = f(*[a + hh * b for a, b in zip(y0, k1)])
    k3 = f(*[a + hh * b for a, b in zip(y0, k2)])
    k4 = f(*[a + h * b for a, b in zip(y0, k3)])
    h6 = h / 6.0
    y = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y0, k1, k2, k3, k4)]
    qn = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
    return (y[3] / qn, y[4] / qn, y[5] / qn, y[6] / qn), (y[0], y[1], y[2])

