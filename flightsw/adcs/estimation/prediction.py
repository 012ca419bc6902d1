"""The estimator's prediction step over ``dt`` (flightsw/adcs/estimation/ekf.py gives the equations):
in sub-steps of at most ``max_substep_s`` and ``max_substep_rotation_rad``, the covariance by
``P <- Phi P Phi^T + Q`` with ``F`` at the sub-step's start, then ``(q, w)`` by one RK4 step of the
flight's rigid-body model, the wheel momentum and torque held."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.covariance import transition_matrix
from flightsw.adcs.estimation.error_dynamics import error_dynamics_diagonal, error_dynamics_matrix
from flightsw.adcs.estimation.process_noise import ProcessNoise
from flightsw.adcs.estimation.rigid_body_model import InertiaForms, rk4_step

if TYPE_CHECKING:
    from flightsw.adcs.estimation.ekf_params import EkfParams


def substeps(dt: float, rotation_rate: float, p: EkfParams) -> tuple[int, float]:
    """Number and length (s) of the sub-steps over ``dt`` (s): at most ``max_substep_s`` and
    ``max_substep_rotation_rad`` at ``rotation_rate`` (rad/s) each, at most ``max_substeps``."""
    n = max(1, math.ceil(dt / p.max_substep_s - 1e-9),
            math.ceil(rotation_rate * dt / p.max_substep_rotation_rad - 1e-9))
    n = min(n, p.max_substeps)
    return n, dt / n


def predict(q_bi: np.ndarray, w_bi: np.ndarray, pm: np.ndarray, dt: float, c: InertiaForms,
            h_wheels: np.ndarray, torque: np.ndarray, torque_states: bool, field: np.ndarray | None,
            moments: np.ndarray | None, noise: ProcessNoise, p: EkfParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, w, P)`` after ``dt`` (s) from ``(q_bi, w_bi, pm)``.  ``c``: the flown inertia's forms;
    ``h_wheels`` (N m s) and ``torque`` (N m, the known one plus the estimated) held, body axes;
    ``torque_states``, ``field`` (T, body axes; with dipole states) and ``moments`` (the model's
    ``diag J``, kg m^2; with inertia states) select the optional columns of ``F``."""
    rotation_rate = float(np.linalg.norm(w_bi)) + float(np.linalg.norm(h_wheels)) / c.jmin
    n, h = substeps(dt, rotation_rate, p)
    qd = noise.over(h)
    hw_t, tq_t = tuple(h_wheels.tolist()), tuple(torque.tolist())
    q, w = tuple(q_bi.tolist()), tuple(w_bi.tolist())
    fb = None if field is None else tuple(field.tolist())
    mo = None if moments is None else tuple(moments.tolist())
    for _ in range(n):
        if c.diag is not None:
            f = error_dynamics_diagonal(w, c.diag[0], c.diag[1], hw_t, len(pm), torque_states, fb, mo, tq_t)
        else:
            f = error_dynamics_matrix(np.array(w), c.j, h_wheels, c.jinv, torque_states, field, moments, torque)
        phi = transition_matrix(f, h)
        pm = phi @ pm @ phi.T + qd
        q, w = rk4_step(q, w, h, c.jf, c.kf, hw_t, tq_t)
    return quat.normalise(np.array(q)), np.array(w), pm
