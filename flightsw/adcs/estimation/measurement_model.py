"""The estimator's vector measurement model (flightsw/adcs/estimation/ekf.py gives the equations):
a unit vector ``b_meas = A(q) r + v`` seen in body axes, its tangent-plane innovation at the
predicted ``b = A(q) r``, its attitude Jacobian ``H = [[b x], 0]``, and the multiplicative attitude
error ``q_true = dq(dtheta) (x) q_est`` (Markley & Crassidis 2014, Ch. 6)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat


@dataclass(frozen=True)
class VectorMeasurement:
    """One unit-vector observation: ``b_sbc`` measured in body axes, ``r_ref`` the same direction
    in the inertial frame (from the onboard models: IGRF, sun almanac, star catalogue), ``sigma_rad``
    its tangential 1-sigma per axis (e.g. magnetometer ``0.5 uT / |B|``).  Vectors are normalised on
    construction; ValueError for non-finite, zero or wrongly shaped vectors and non-positive sigma."""

    b_sbc: np.ndarray
    r_ref: np.ndarray
    sigma_rad: float
    name: str = ""

    def __post_init__(self) -> None:
        for nm in ("b_sbc", "r_ref"):
            a = np.array(getattr(self, nm), dtype=float).reshape(-1)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise ValueError(f"VectorMeasurement.{nm} must be a finite 3-vector, got {a!r}")
            n = math.sqrt(float(a @ a))
            if not n > 1e-300:
                raise ValueError(f"VectorMeasurement.{nm} must be non-zero")
            object.__setattr__(self, nm, a / n)
        s = self.sigma_rad
        if isinstance(s, bool) or not isinstance(s, (int, float, np.floating)) or \
                not (math.isfinite(s) and s > 0.0):
            raise ValueError(f"VectorMeasurement.sigma_rad must be a positive finite number, got {s!r}")
        object.__setattr__(self, "sigma_rad", float(s))


@dataclass(frozen=True)
class MeasurementResult:
    """Outcome for one vector of an update: ``accepted`` (passed the gate and was used), ``nis``
    (2-dof normalised innovation squared against the prior), ``innovation_sbc`` (tangent-plane
    innovation at the prior, body axes, rad: from ``A r`` towards ``b_meas``, length the angle
    between them), ``name`` copied from the measurement."""

    accepted: bool
    nis: float
    innovation_sbc: np.ndarray
    name: str = ""


def stack_measurements(measurements: Sequence[VectorMeasurement],
                       sigma_floor_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference and measured vectors as (m, 3) arrays and their variances ``sigma^2`` (m,),
    each ``sigma`` floored at ``sigma_floor_rad``; TypeError naming any item not a VectorMeasurement."""
    m = len(measurements)
    refs = np.empty((m, 3))
    meas = np.empty((m, 3))
    r_var = np.empty(m)
    for k, z in enumerate(measurements):
        if not isinstance(z, VectorMeasurement):
            raise TypeError(f"measurements[{k}] must be a VectorMeasurement, got {type(z).__name__}")
        refs[k] = z.r_ref
        meas[k] = z.b_sbc
        s = max(z.sigma_rad, sigma_floor_rad)
        r_var[k] = s * s
    return refs, meas, r_var


# ------------------------------------------------------------------------------------ helpers

def skew_stack(v: np.ndarray) -> np.ndarray:
    """``[v_k x]`` for each row of an (m, 3) array: shape (m, 3, 3)."""
    m = v.shape[0]
    s = np.zeros((m, 3, 3))
    s[:, 0, 1] = -v[:, 2]
    s[:, 0, 2] = v[:, 1]
    s[:, 1, 0] = v[:, 2]
    s[:, 1, 2] = -v[:, 0]
    s[:, 2, 0] = -v[:, 1]
    s[:, 2, 1] = v[:, 0]
    return s


def apply_error(q_bi: np.ndarray, dtheta_rad: np.ndarray) -> np.ndarray:
    """``dq(dtheta) (x) q``: the attitude a body-frame rotation error ``dtheta`` (rad) away."""
    dtheta = np.asarray(dtheta_rad, dtype=float)
    ang = float(np.linalg.norm(dtheta))
    if ang < 1e-300:
        return quat.normalise(q_bi)
    return quat.normalise(quat.multiply(quat.from_axis_angle(dtheta, ang), q_bi))


def attitude_error_rad(q_true: np.ndarray, q_est: np.ndarray) -> np.ndarray:
    """Rotation vector ``dtheta`` (rad, body axes) with ``q_true = dq(dtheta) (x) q_est``."""
    dq = quat.normalise(quat.multiply(q_true, quat.conjugate(q_est)))
    s = float(np.linalg.norm(dq[:3]))
    if s < 1e-300:
        return np.zeros(3)
    return dq[:3] * (2.0 * math.atan2(s, dq[3]) / s)


def tangent_innovation(b_meas: np.ndarray, b_pred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-plane innovations (rows, rad) of unit vectors ``b_meas`` at ``b_pred`` (both (m, 3)),
    and a mask of the antipodal rows, where the direction is undefined (returned as zero)."""
    c = np.einsum("ij,ij->i", b_meas, b_pred)
    yt = b_meas - c[:, None] * b_pred
    s = np.sqrt(np.einsum("ij,ij->i", yt, yt))
    ang = np.arctan2(s, c)
    ok = s > 1e-15
    scale = np.where(ok, ang / np.where(ok, s, 1.0), 0.0)
    return yt * scale[:, None], (~ok) & (c < 0.0)


def attitude_jacobians(b_pred_sbc: np.ndarray) -> np.ndarray:
    """Attitude columns of ``H`` for each predicted vector ``b = A r`` (rows of an (m, 3) array):
    ``d(A r)/d(dtheta) = [b x]``, shape (m, 3, 3).  The filter's update uses exactly this."""
    return skew_stack(b_pred_sbc)


def vector_measurement_jacobian(q_bi: np.ndarray, r_ref: np.ndarray) -> np.ndarray:
    """``H = [[A(q) r x], 0]`` (3x6): sensitivity of ``A(q) r`` to the error state ``(dtheta, dw)``."""
    h = np.zeros((3, 6))
    b = quat.to_dcm(q_bi) @ np.asarray(r_ref, dtype=float)
    h[:, :3] = attitude_jacobians(b[None, :])[0]
    return h
