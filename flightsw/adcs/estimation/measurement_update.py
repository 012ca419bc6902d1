"""The estimator's measurement update (flightsw/adcs/estimation/ekf.py, "Update"): each unit vector
gated on its own against the prior by its 2-dof NIS, then the accepted ones fused as one batch by an
iterated EKF (Bell & Cathey 1993, "The iterated Kalman filter update as a Gauss-Newton method",
IEEE TAC 38(2)) with the Joseph-form covariance.  Only the attitude columns of ``H`` are non-zero."""
from __future__ import annotations

import math

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.measurement_model import apply_error, attitude_jacobians, tangent_innovation


def prior_nis(q_bi: np.ndarray, p_att: np.ndarray, refs: np.ndarray, meas: np.ndarray,
              r_var: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vector's NIS ``y^T S^-1 y`` at the prior (``pi^2 / trace S`` for an antipodal one), its
    tangent-plane innovation ``y`` and attitude Jacobian ``[b x]``: shapes (m,), (m, 3), (m, 3, 3).
    ``q_bi`` the prior attitude, ``p_att`` its 3x3 covariance block (rad^2), ``refs`` and ``meas``
    (m, 3) unit vectors (inertial, body), ``r_var`` (m,) their variances (rad^2)."""
    bp = refs @ quat.to_dcm(q_bi).T
    y, degenerate = tangent_innovation(meas, bp)
    hs = attitude_jacobians(bp)                               # (m, 3, 3)
    s_blocks = hs @ p_att @ hs.transpose(0, 2, 1)
    s_blocks[:, [0, 1, 2], [0, 1, 2]] += r_var[:, None]
    nis = np.einsum("ij,ij->i", y, np.linalg.solve(s_blocks, y[:, :, None])[:, :, 0])
    if degenerate.any():
        nis[degenerate] = math.pi ** 2 / np.trace(s_blocks[degenerate], axis1=1, axis2=2)
    return nis, y, hs


def iterated_update(q_bi: np.ndarray, p_prior: np.ndarray, refs: np.ndarray, meas: np.ndarray,
                    r_var: np.ndarray, h_att: np.ndarray, y: np.ndarray, threshold_rad: float,
                    max_iterations: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The error-state correction ``dx``, the posterior covariance and the number of linearisations
    for the accepted vectors (``refs``, ``meas``, ``r_var`` as in :func:`prior_nis`; ``h_att``, ``y``
    their prior Jacobians and innovations).  Re-linearised at ``q_bi (+) dx`` while the attitude
    correction moves by more than ``threshold_rad``, at most ``max_iterations`` times::

        K_i = P H_i^T (H_i P H_i^T + R)^-1,   dx_{i+1} = K_i (y_i + H_i dx_i)
        P+ = (I - K H) P (I - K H)^T + K R K^T
    """
    k = len(refs)
    rdiag = np.repeat(r_var, 3)
    ha = h_att.reshape(3 * k, 3)                               # attitude columns of H
    ya = y.reshape(-1)
    dx = np.zeros(len(p_prior))
    it = 0
    while True:
        it += 1
        pht = p_prior[:, :3] @ ha.T                            # P H^T, (n, 3k)
        s = ha @ pht[:3] + np.diag(rdiag)
        k_gain = np.linalg.solve(s, pht.T).T                   # P H^T S^-1 (S symmetric)
        dx_new = k_gain @ (ya + ha @ dx[:3])
        moved = float(np.linalg.norm(dx_new[:3] - dx[:3]))
        dx = dx_new
        if moved <= threshold_rad or it >= max_iterations:
            break
        bpi = refs @ quat.to_dcm(apply_error(q_bi, dx[:3])).T
        ya = tangent_innovation(meas, bpi)[0].reshape(-1)
        ha = attitude_jacobians(bpi).reshape(3 * k, 3)
    ikh = np.eye(len(p_prior))
    ikh[:, :3] -= k_gain @ ha
    return dx, ikh @ p_prior @ ikh.T + (k_gain * rdiag) @ k_gain.T, it
