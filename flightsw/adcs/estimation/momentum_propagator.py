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
    def __init__(self, inertia_kgm2: np.ndarray) -> None:
        self.set_inertia(inertia_kgm2)
        self.t_s: float | None = None
        self.q = np.array([0.0, 0.0, 0.0, 1.0])
        self.h_i = np.zeros(3)
        self.torque_i = np.zeros(3)

    def set_inertia(self, inertia_kgm2: np.ndarray) -> None:
        """The mass model (kg m^2, 3x3); call it before :meth:`seed` (the held momentum is J w + h_w)."""
        self.j = np.asarray(inertia_kgm2, dtype=float)
        self.j_inv = np.linalg.inv(self.j)

    @property
    def seeded(self) -> bool:
        return self.t_s is not None

    def seed(self, t_s: float, q_bi: np.ndarray, w_bi: np.ndarray, h_w: np.ndarray,
             known_torque_sbc: np.ndarray) -> None:
        """Start from the estimate at ``t_s``; the known external torque (body axes, N m) is held
        fixed in inertial axes until the next seed."""
        a = quat.to_dcm(q_bi)
        self.t_s, self.q = t_s, np.asarray(q_bi, dtype=float)
        self.h_i = a.T @ (self.j @ np.asarray(w_bi, dtype=float) + h_w)
        self.torque_i = a.T @ np.asarray(known_torque_sbc, dtype=float)

    def rate(self, t_s: float, h_w_at: Callable[[float], np.ndarray]) -> np.ndarray:
        """w at the current attitude, at time ``t_s`` (rad/s, body axes)."""
        h_i = self.h_i + self.torque_i * (t_s - self.t_s)
        return self.j_inv @ (quat.to_dcm(self.q) @ h_i - h_w_at(t_s))

    def advance(self, t_s: float, h_w_at: Callable[[float], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Attitude and rate at ``t_s`` (>= the last time), with ``h_w_at(t)`` the wheel momentum."""
        if self.t_s is None:
            raise RuntimeError("MomentumPropagator.advance before seed")
        span = t_s - self.t_s
        n = max(1, math.ceil(span / MAX_STEP_S - 1e-9)) if span > 0 else 0
        for _ in range(n):
            h = span / n
            w0 = self.rate(self.t_s, h_w_at)
            q_mid = quat.propagate(self.q, w0, 0.5 * h)
            q_keep, self.q = self.q, q_mid
            w_mid = self.rate(self.t_s + 0.5 * h, h_w_at)
            self.h_i = self.h_i + self.torque_i * h
            self.q = quat.propagate(q_keep, w_mid, h)
            self.t_s += h
        return self.q, self.rate(self.t_s, h_w_at)
