"""Attitude and rate between two estimates, from the conserved angular momentum.

The 10 Hz control stage needs the attitude and rate at its own ticks, the estimator gives them once
a cycle.  The total angular momentum H = J w + h_w changes in inertial axes only by the external
torque T (its known part: the coils' m x B and the gravity gradient), so with the measured wheel
momentum h_w(t) (flightsw/adcs/estimation/wheel_momentum.py):

    H_I(t) = H_I(t0) + int A(q)^T T dt,   w(t) = J^-1 (A(q) H_I - h_w(t)),   dq/dt = 1/2 [w; 0] (x) q

seeded from the estimate (q0, w0) at t0 with H_I = A(q0)^T (J w0 + h_w(t0)) and integrated in steps
of at most ``MAX_STEP_S`` with the rate at the step's midpoint (second order).  Wheel torques need
not be known: they are internal.  J is the whole spacecraft's inertia, rotors included (as the EKF).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from flightsw.adcs import quaternion as quat

MAX_STEP_S = 0.05


class MomentumPropagator:
    """Plain floats inside (flightsw/adcs/quaternion.py), numpy's operations in its order, so the
    same bits: ``A(q) H_I`` stays numpy's product (``quat.mat_vec_blas``), ``J^-1`` (diagonal) a row
    sum."""

    def __init__(self, inertia_kgm2: np.ndarray) -> None:
        self.set_inertia(inertia_kgm2)
        self.t_s: float | None = None
        self._q: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)
        self._h_i: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._torque_i: tuple[float, ...] = (0.0, 0.0, 0.0)

    def set_inertia(self, inertia_kgm2: np.ndarray) -> None:
        """The mass model (kg m^2, 3x3); call it before :meth:`seed` (the held momentum is J w + h_w)."""
        self.j = np.asarray(inertia_kgm2, dtype=float)
        self._jf = tuple(self.j.ravel().tolist())
        self._jinvf = tuple(np.linalg.inv(self.j).ravel().tolist())

    @property
    def seeded(self) -> bool:
        return self.t_s is not None

    @property
    def torque_i(self) -> np.ndarray:
        """The known external torque held fixed in inertial axes (N m)."""
        return np.array(self._torque_i)

    def seed(self, t_s: float, q_bi: np.ndarray, w_bi: np.ndarray, h_w: np.ndarray,
             known_torque_sbc: np.ndarray) -> None:
        """Start from the estimate at ``t_s``; the known external torque (body axes, N m) is held
        fixed in inertial axes until the next seed."""
        q = tuple(np.asarray(q_bi, dtype=float).tolist())
        a = quat.to_dcm_f(q)
        jw = quat.mat_vec_f(self._jf, quat.as_floats(np.asarray(w_bi, dtype=float)))
        hw = quat.as_floats(np.asarray(h_w, dtype=float))
        self.t_s, self._q = t_s, q
        self._h_i = quat.mat_t_vec_f(a, (jw[0] + hw[0], jw[1] + hw[1], jw[2] + hw[2]))
        self._torque_i = quat.mat_t_vec_f(a, quat.as_floats(np.asarray(known_torque_sbc, dtype=float)))

    def _rate(self, q, t_s: float, h_w_at: Callable[[float], np.ndarray]) -> tuple[float, float, float]:
        """w at attitude ``q`` and time ``t_s`` (rad/s, body axes)."""
        dt = t_s - self.t_s
        (h0, h1, h2), (n0, n1, n2) = self._h_i, self._torque_i
        l0, l1, l2 = quat.mat_vec_blas(quat.to_dcm_f(q), (h0 + n0 * dt, h1 + n1 * dt, h2 + n2 * dt))
        w0, w1, w2 = quat.as_floats(h_w_at(t_s))
        return quat.mat_vec_f(self._jinvf, (l0 - w0, l1 - w1, l2 - w2))

    def advance(self, t_s: float, h_w_at: Callable[[float], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Attitude and rate at ``t_s`` (>= the last time), with ``h_w_at(t)`` the wheel momentum."""
        if self.t_s is None:
            raise RuntimeError("MomentumPropagator.advance before seed")
        span = t_s - self.t_s
        n = max(1, math.ceil(span / MAX_STEP_S - 1e-9)) if span > 0 else 0
        for _ in range(n):
            h = span / n
            w0 = self._rate(self._q, self.t_s, h_w_at)
            q_mid = quat.propagate_f(self._q, w0, 0.5 * h)
            w_mid = self._rate(q_mid, self.t_s + 0.5 * h, h_w_at)
            (h0, h1, h2), (n0, n1, n2) = self._h_i, self._torque_i
            self._h_i = (h0 + n0 * h, h1 + n1 * h, h2 + n2 * h)
            self._q = quat.propagate_f(self._q, w_mid, h)
            self.t_s += h
        return np.array(self._q), np.array(self._rate(self._q, self.t_s, h_w_at))
