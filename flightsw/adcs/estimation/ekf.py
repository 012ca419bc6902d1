"""Gyro-less full-state attitude estimator: a multiplicative extended Kalman filter (MEKF).

The ESL/Steyn tradition estimates attitude *and* body rate from vector sensors alone, with the rigid
body's Euler equation as the rate model (no gyro).  It is written here as a multiplicative EKF
(Lefferts, Markley & Shuster 1982, "Kalman filtering for spacecraft attitude estimation", J. Guidance
5(5); Markley & Crassidis 2014, "Fundamentals of Spacecraft Attitude Determination and Control",
Ch. 6): the global state keeps a unit quaternion, the filter's 6-element error state is a small
rotation plus a rate error, and each update is folded back into the quaternion by a rotation.

Conventions (flightsw/adcs/quaternion.py, same as plant/dynamics.py): scalar-last ``q_bi``, Shuster
product, ``A(q_bi)`` maps inertial to body components.

State and error state
    ``x = (q_bi, w_bi)``: attitude and body rate relative to inertial in body axes, rad/s.
    ``dx = (dtheta, dw)`` with ``q_true = dq(dtheta) (x) q_est``, ``dq(dtheta)`` the rotation by
    ``|dtheta|`` about ``dtheta`` (so ``A_true ~ (I - [dtheta x]) A_est``, dtheta in body axes, rad),
    and ``w_true = w_est + dw``.  ``P = E[dx dx^T]``, 6x6, in rad^2, rad^2/s, rad^2/s^2.

Rate model (Euler's equation of a gyrostat; Markley & Crassidis Ch. 3, Hughes 1986)::

    J dw/dt = N - w x (J w + h_w)

``J``: inertia of the whole spacecraft *including* the wheel rotors (kg m^2); ``h_w``: the wheels'
momentum relative to the body, ``sum_i Iw_i Omega_i a_i`` (N m s, from wheel speed telemetry);
``N``: total known torque on the body (N m): external torques the caller models (magnetic
``m x B``, gravity gradient, ...) plus the reaction of the wheel motors, ``-dh_w/dt = -sum_i tau_i a_i``.
(This is plant/dynamics.py's equation rewritten with relative wheel momentum; both give the same
motion.)  ``h_w`` and ``N`` are held over a propagate call.  Kinematics
``dq/dt = 1/2 [w; 0] (x) q``.  The state is integrated by classical RK4 in ``(q, w)`` over
sub-steps of at most ``max_substep_s`` and with ``(|w| + |h_w| / J_min) h`` at most
``max_substep_rotation_rad`` (the rotation and the wheels' gyroscopic coupling per sub-step), then
``q`` is normalised.

Linearised error dynamics (Markley & Crassidis Ch. 6 for the attitude part; the rate block is the
Jacobian of Euler's equation, ``d(w x L)/dw = [w x] J - [L x]`` with ``L = J w + h_w``)::

    d(dtheta)/dt = -[w x] dtheta + dw + n_theta
    d(dw)/dt     = J^-1 ([L x] - [w x] J) dw + n_w

    F = [[-[w x], I], [0, J^-1 ([L x] - [w x] J)]]

The transition matrix over a sub-step ``h`` is the third-order series ``Phi = I + F h + (F h)^2/2 +
(F h)^3/6``; the sub-step limits keep ``|F h|`` of order 0.1 (the ``I h`` coupling is nilpotent and
exact at second order), so the truncation ``(F h)^4/24`` is of order 1e-5.
Process noise: white rate random walk ``n_w`` of density ``sigma_w^2`` (``rate_random_walk``,
rad/s/sqrt(s): unmodelled torque / J) and a small attitude noise ``n_theta`` of density ``sigma_a^2``
(``attitude_noise``, rad/sqrt(s): integration and model error).  Discretised as the continuous white
noise acceleration model (Bar-Shalom, Li & Kirubarajan 2001, "Estimation with Applications to
Tracking and Navigation", Sec. 6.2.2), per axis::

    Q = [[sigma_a^2 h + sigma_w^2 h^3/3, sigma_w^2 h^2/2], [sigma_w^2 h^2/2, sigma_w^2 h]]

    P <- Phi P Phi^T + Q

Measurement model (unit vectors: magnetometer, sun sensors, star tracker star vectors)
    ``b_meas = A(q) r + v``, ``r`` the reference direction in the inertial frame.  Predicted
    ``b = A(q_est) r``; with the error convention above ``A_true r ~ b + [b x] dtheta``, so::

        H = [[b x], 0]   (3x6)

    ``R = sigma^2 I`` (Shuster's QUEST measurement model, Shuster & Oh 1981; ``sigma`` the tangential
    error of the unit vector per axis, rad, floored at ``measurement_sigma_floor_rad``).  Because
    ``H^T b = 0``, ``b`` is an eigenvector of ``S = H P H^T + R`` and any component of the
    innovation along ``b`` has no effect on the update: the model is the 2-degree-of-freedom
    tangent-plane measurement.  The innovation is taken in that plane, as the logarithm map of the
    sphere at ``b`` (the direction from ``b`` towards ``b_meas``, length the angle between them)::

        c = b . b_meas,   y_t = (b_meas - c b) * atan2(|b_meas - c b|, c) / |b_meas - c b|

    To first order it equals the plain difference ``b_meas - b`` without its second-order radial
    part, and unlike the difference it grows monotonically up to 180 deg (an antipodal vector has
    no tangential difference but is pi away).  For a rotation error perpendicular to ``b`` it
    is exactly ``H dtheta``.  Gating and the normalised innovation squared use it::

        NIS = y_t^T S^-1 y_t   ~ chi-square with 2 degrees of freedom for a consistent filter

    (for an exactly antipodal vector, ``NIS = pi^2 / trace(S)``).

Update
    All vectors of one call are gated first against the prior, each on its own
    (``NIS <= gate_chi2``, default the 2-dof 99.9 % point ``-2 ln(0.001) = 13.82``; gated vectors are
    not used and are counted in ``rejected_by_gate``).  The accepted ones are processed as one batch
    by an iterated EKF (Bell & Cathey 1993, "The iterated Kalman filter update as a Gauss-Newton
    method", IEEE TAC 38(2))::

        K_i = P H_i^T (H_i P H_i^T + R)^-1,   dx_{i+1} = K_i (y_i + H_i dx_i)

    re-linearised at ``x_prior (+) dx_i`` while the attitude correction moves by more than
    ``iteration_threshold_rad`` (so a converged filter does a single pass, and a 20 deg initial error
    with 0.02 deg star vectors does not leave a linearisation error the gate would then reject).
    The covariance takes the Joseph form ``P = (I - K H) P (I - K H)^T + K R K^T``.  The reset
    Jacobian of the attitude error (second order) is neglected, as usual for the MEKF.

Torque states (optional, ``torque_random_walk_nm_sqrt_s > 0``)
    The unmodelled external torque (residual dipole m x B, aerodynamic, solar pressure) is what
    limits a gyro-less filter once the known torques are right: a constant torque ``a J`` biases the
    attitude by about ``a / wn^2`` of the filter's bandwidth.  With torque states the state is
    ``(q, w, b)``, ``b`` a body-fixed torque (N m) added to the known one and modelled as a random
    walk of density ``sigma_b`` (it follows a residual dipole's torque as the field turns)::

        d(dw)/dt = ... + J^-1 db,   d(db)/dt = n_b,   F gains the block J^-1 in rows 3-5, columns 6-8

    and ``Q`` the diagonal ``sigma_b^2 h`` on the bias (its coupling into rate over a sub-step,
    second order in ``h``, neglected).  ``P`` is then 9x9.

Residual dipole states (optional, ``dipole_random_walk_am2_sqrt_s > 0``)
    Most of a small satellite's unmodelled torque is its residual magnetic dipole ``m`` (A m^2,
    body-fixed) in the field ``B`` (T, body axes), which turns with the attitude and along the orbit:
    a free torque state must then follow ``m x B`` as a random walk, which costs knowledge.  With
    dipole states ``m`` is estimated as a constant (a slow random walk of density ``sigma_m``) and
    its torque ``m x B = -[B x] m`` is added to the known one, ``B`` the onboard field model in body
    axes given to :meth:`Ekf.propagate` (the magnetic disturbance torque ``m x B``: Wertz 1978,
    "Spacecraft Attitude Determination and Control", Ch. 17; the error dynamics below follow from
    the rate equation as for the torque states)::

        d(dw)/dt = ... + J^-1 (-[B x]) dm,   d(dm)/dt = n_m

    The states follow the torque states when both are on (``P`` 12x12).  ``m`` is observable as
    ``B`` turns in body axes (twice an orbit when inertially fixed), a constant torque is not: the
    torque states keep the rest (aerodynamic, solar pressure).

Inertia states (optional, ``inertia_random_walk_sqrt_s > 0``)
    ``J`` is the ground's mass model; the body's principal moments may be a few per cent off.  Then
    every rate change the model predicts (a slew, a target pass: the wheels' reaction in Euler's
    equation) is wrong by as much, an unmodelled acceleration a filter tuned for quiet pointing
    cannot follow (its attitude lags by hundreds of arcsec and its NIS health trips).  With inertia
    states the filter estimates ``epsilon``, the relative error of each principal moment, and flies
    ``J_e = J + diag(J_11 e_1, J_22 e_2, J_33 e_3)`` (in-orbit inertia estimation by an EKF with the
    inertia in its state, as flown on UoSAT-12: Bordany, Steyn & Crawford 2000, "In-orbit estimation
    of the inertia matrix and thruster parameters of UoSAT-12", AIAA/USU Conference on Small
    Satellites; the moments are observable whenever the body is accelerated).  From
    ``J_e dw/dt = N - w x (J_e w + h_w)``, with ``D = diag(J_ii)`` and ``a = dw/dt``::

        d(dw)/dt = ... - J_e^-1 (D diag(a) + [w x] D diag(w)) de,   d(de)/dt = n_e

    ``epsilon`` is clamped to +-``MAX_INERTIA_ERROR``, so for a diagonal ``J`` (the flight's) ``J_e``
    stays positive definite (for another ``J`` an indefinite ``J_e`` is refused by ``propagate``).
    They are the last states (``P`` up to 15x15).

After every propagate and update ``P`` is symmetrised and its eigenvalues are floored at
``covariance_eigen_floor`` so it stays positive definite.

Health (for FDIR)
    ``healthy`` is false when the state is not finite, when ``sigma_attitude_rad`` (``sqrt`` of the
    trace of the attitude block) or ``sigma_rate_rad_s`` exceed their bounds, or when the mean NIS
    per vector over the last ``nis_window`` vectors (each clipped at the gate, gated ones included)
    exceeds ``nis_mean_max`` (expected 2).  It is not latched: FDIR debounces it and re-initialises.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, fields
from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat

# ------------------------------------------------------------------------------------ constants

#: Chi-square 99.9 % point for 2 degrees of freedom, ``-2 ln(1 - 0.999)``: a unit-vector error has
#: two degrees of freedom (Shuster & Oh 1981).  (The 3-dof point would be 16.27.)
CHI2_2DOF_999: float = -2.0 * math.log(1.0 - 0.999)


# ------------------------------------------------------------------------------------ parameters

#: Random walk densities whose zero leaves their states out of the filter.
OPTIONAL_STATES = ("torque_random_walk_nm_sqrt_s", "dipole_random_walk_am2_sqrt_s", "inertia_random_walk_sqrt_s")
#: Largest relative error of a principal moment the inertia states may reach.
MAX_INERTIA_ERROR = 0.5

@dataclass(frozen=True)
class EkfParams:
    """Estimator parameters (SI units).  Every field is validated; a bad value raises ValueError
    naming the field.

    rate_random_walk_rad_s_sqrt_s
        Rate random walk density ``sigma_w`` (rad/s/sqrt(s)): unmodelled torque over inertia.
        Default 1e-5: about 3e-6 N m of unmodelled torque (gravity gradient peak 2.8e-7 N m,
        aerodynamic, solar pressure, residual dipole, torquer error) on the smallest axis
        (0.30 kg m^2) over one 1 s step.
    attitude_noise_rad_sqrt_s
        Attitude noise density ``sigma_a`` (rad/sqrt(s)).  Default 1e-6 (0.2 arcsec over 1 s).
    initial_sigma_attitude_rad, initial_sigma_rate_rad_s
        Per-axis 1-sigma used by ``initialise`` when no ``P0`` is given.  Defaults 20 deg and
        1 deg/s (a start from a coarse attitude after detumbling).
    measurement_sigma_floor_rad
        Smallest vector sigma used (regularises ``R``).  Default 1e-6 rad.
    gate_chi2
        Per-vector innovation gate on the 2-dof NIS; ``math.inf`` disables gating.  Default 13.82.
    max_iterations, iteration_threshold_rad
        Iterated update: at most this many linearisations; re-linearise while the attitude
        correction moved by more than the threshold.  Defaults 5 and 1e-3 rad (the linearisation
        error left is then below ``1e-3^2`` rad, far below the star tracker's 3.5e-4 rad).
    max_substep_s, max_substep_rotation_rad, max_substeps
        Propagation sub-step limits (time and rotation angle) and the cap on sub-steps per call
        (bounded work per tick).  Defaults 1.0 s, 0.1 rad, 50.
    covariance_eigen_floor
        Floor of the eigenvalues of ``P`` (mixed units, taken as numbers).  Default 1e-18.
    nis_window, nis_min_samples, nis_mean_max
        NIS health: window length in vectors, samples needed before it is judged, and the bound on
        the mean per-vector NIS (expected 2).  Defaults 60, 10, 4.0 (the 99.9 % point of the mean of
        60 consistent vectors is about 2.9; the margin covers non-Gaussian sensor errors).
    max_sigma_attitude_rad, max_sigma_rate_rad_s
        Health bounds on ``sqrt(trace)`` of the attitude and rate blocks.  Defaults 1.0 rad and
        0.1 rad/s (the default initial covariance, 35 deg and 1.7 deg/s RSS, is within them).
    torque_random_walk_nm_sqrt_s, initial_sigma_torque_nm
        Torque states (module docstring): their random walk density (N m/sqrt(s); 0, the default,
        leaves them out) and initial per-axis sigma (default 1e-6 N m: a 0.05 A m^2 dipole in 20 uT).
    dipole_random_walk_am2_sqrt_s, initial_sigma_dipole_am2
        Residual dipole states (module docstring): random walk density (A m^2/sqrt(s); 0, the
        default, leaves them out) and initial per-axis sigma (default 0.05 A m^2, about 2.5 mA m^2
        per kg for 20 kg, above the 1 mA m^2/kg a magnetically clean small satellite is built to).
    inertia_random_walk_sqrt_s, initial_sigma_inertia
        Inertia states (module docstring): random walk density of the relative moment errors
        (1/sqrt(s); 0, the default, leaves them out) and their initial per-axis sigma (default 0.05:
        a 20 kg satellite's mass model from CAD and a measured mass, about 3 % 1 sigma, with margin).
    """

    rate_random_walk_rad_s_sqrt_s: float = 1e-5
    attitude_noise_rad_sqrt_s: float = 1e-6
    initial_sigma_attitude_rad: float = math.radians(20.0)
    initial_sigma_rate_rad_s: float = math.radians(1.0)
    measurement_sigma_floor_rad: float = 1e-6
    gate_chi2: float = CHI2_2DOF_999
    max_iterations: int = 5
    iteration_threshold_rad: float = 1e-3
    max_substep_s: float = 1.0
    max_substep_rotation_rad: float = 0.1
    max_substeps: int = 50
    covariance_eigen_floor: float = 1e-18
    nis_window: int = 60
    nis_min_samples: int = 10
    nis_mean_max: float = 4.0
    max_sigma_attitude_rad: float = 1.0
    max_sigma_rate_rad_s: float = 0.1
    torque_random_walk_nm_sqrt_s: float = 0.0
    initial_sigma_torque_nm: float = 1e-6
    dipole_random_walk_am2_sqrt_s: float = 0.0
    initial_sigma_dipole_am2: float = 0.05
    inertia_random_walk_sqrt_s: float = 0.0
    initial_sigma_inertia: float = 0.05

    def __post_init__(self) -> None:
        ints = {"max_iterations", "max_substeps", "nis_window", "nis_min_samples"}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ints:
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                    raise ValueError(f"EkfParams.{f.name} must be an integer >= 1, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"EkfParams.{f.name} must be a number, got {v!r}")
            ok = (v > 0.0 or (f.name in OPTIONAL_STATES and v == 0.0)) and \
                (math.isfinite(v) or (f.name == "gate_chi2" and v == math.inf))
            if not ok:
                raise ValueError(f"EkfParams.{f.name} must be a positive finite number, got {v!r}")
        if self.nis_min_samples > self.nis_window:
            raise ValueError(f"EkfParams.nis_min_samples ({self.nis_min_samples}) must not exceed "
                             f"nis_window ({self.nis_window})")


# ------------------------------------------------------------------------------------ measurements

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


def error_dynamics_matrix(w_bi: np.ndarray, inertia: np.ndarray, h_wheels_sbc: np.ndarray,
                          inertia_inv: np.ndarray | None = None, torque_states: bool = False,
                          field_sbc_t: np.ndarray | None = None, moments_kg_m2: np.ndarray | None = None,
                          torque_sbc: np.ndarray | None = None) -> np.ndarray:
    """Continuous error-dynamics matrix ``F`` at rate ``w_bi`` (see the module docstring): 6x6,
    plus 3 torque-state columns with ``torque_states``, plus 3 dipole-state columns when the field
    ``field_sbc_t`` (T, body axes) is given, plus 3 inertia-state columns when the model's principal
    moments ``moments_kg_m2`` (``diag J``, kg m^2) and the total torque ``torque_sbc`` (N m) are.
    ``inertia`` is then the estimated ``J_e``."""
    w = np.asarray(w_bi, dtype=float)
    j = np.asarray(inertia, dtype=float)
    jinv = np.linalg.inv(j) if inertia_inv is None else inertia_inv
    wx = quat.skew(w)
    ld = j @ w + np.asarray(h_wheels_sbc, dtype=float)
    n = 6 + 3 * bool(torque_states) + 3 * (field_sbc_t is not None) + 3 * (moments_kg_m2 is not None)
    f = np.zeros((n, n))
    f[:3, :3] = -wx
    f[0, 3] = f[1, 4] = f[2, 5] = 1.0
    f[3:6, 3:6] = jinv @ (quat.skew(ld) - wx @ j)
    k = 6
    if torque_states:
        f[3:6, 6:9] = jinv
        k = 9
    if field_sbc_t is not None:
        f[3:6, k:k + 3] = -jinv @ quat.skew(np.asarray(field_sbc_t, dtype=float))
        k += 3
    if moments_kg_m2 is not None:
        if torque_sbc is None:
            raise ValueError("torque_sbc: the inertia-state columns need the total torque (N m, body axes)")
        d = np.asarray(moments_kg_m2, dtype=float)
        accel = jinv @ (np.asarray(torque_sbc, dtype=float) - quat.cross3(w, ld))
        f[3:6, k:k + 3] = -jinv @ (np.diag(d * accel) + wx * (d * w))
    return f


def _error_dynamics_diagonal(w: Sequence[float], j: Sequence[float], jinv: Sequence[float],
                             hw: Sequence[float], n: int, torque_states: bool,
                             field: Sequence[float] | None, moments: Sequence[float] | None,
                             torque: Sequence[float]) -> np.ndarray:
    """:func:`error_dynamics_matrix` for a diagonal inertia (``j``, ``jinv``: the diagonals), written
    out on floats and made in one array.  With a diagonal J every entry of the numpy products is a
    single product (the others are exact zeros), so the entries are the same bits whichever way the
    products are summed (tests/flightsw/adcs/test_ekf_batched.py)."""
    w0, w1, w2 = w
    j0, j1, j2 = j
    k0, k1, k2 = jinv
    h0, h1, h2 = hw
    l0, l1, l2 = j0 * w0 + h0, j1 * w1 + h1, j2 * w2 + h2          # L = J w + h_w
    f = [0.0] * (n * n)
    f[0:6] = [-0.0, w2, -w1, 1.0, 0.0, 0.0]                        # -[w x], I
    f[n:n + 6] = [-w2, -0.0, w0, 0.0, 1.0, 0.0]
    f[2 * n:2 * n + 6] = [w1, -w0, -0.0, 0.0, 0.0, 1.0]
    # J^-1 ([L x] - [w x] J): [w x] J has entries wx_ik j_k
    r3, r4, r5 = 3 * n + 3, 4 * n + 3, 5 * n + 3
    f[r3:r3 + 3] = [k0 * (0.0 - 0.0 * j0), k0 * (-l2 - -w2 * j1), k0 * (l1 - w1 * j2)]
    f[r4:r4 + 3] = [k1 * (l2 - w2 * j0), k1 * (0.0 - 0.0 * j1), k1 * (-l0 - -w0 * j2)]
    f[r5:r5 + 3] = [k2 * (-l1 - -w1 * j0), k2 * (l0 - w0 * j1), k2 * (0.0 - 0.0 * j2)]
    c = 6                                                          # the next block's first column
    if torque_states:
        f[r3 + 3], f[r4 + 4], f[r5 + 5] = k0, k1, k2
        c = 9
    if field is not None:                                          # -J^-1 [B x]
        b0, b1, b2 = field
        m0, m1, m2 = -k0, -k1, -k2
        f[r3 + c - 3:r3 + c] = [m0 * 0.0, m0 * -b2, m0 * b1]
        f[r4 + c - 3:r4 + c] = [m1 * b2, m1 * 0.0, m1 * -b0]
        f[r5 + c - 3:r5 + c] = [m2 * -b1, m2 * b0, m2 * 0.0]
        c += 3
    if moments is not None:                                        # -J^-1 (D diag(a) + [w x] D diag(w))
        d0, d1, d2 = moments
        t0, t1, t2 = torque
        x0, x1, x2 = quat.cross_f((w0, w1, w2), (l0, l1, l2))
        a0, a1, a2 = k0 * (t0 - x0), k1 * (t1 - x1), k2 * (t2 - x2)
        u0, u1, u2 = d0 * w0, d1 * w1, d2 * w2
        m0, m1, m2 = -k0, -k1, -k2
        f[r3 + c - 3:r3 + c] = [m0 * (d0 * a0 + 0.0 * u0), m0 * (0.0 + -w2 * u1), m0 * (0.0 + w1 * u2)]
        f[r4 + c - 3:r4 + c] = [m1 * (0.0 + w2 * u0), m1 * (d1 * a1 + 0.0 * u1), m1 * (0.0 + -w0 * u2)]
        f[r5 + c - 3:r5 + c] = [m2 * (0.0 + -w1 * u0), m2 * (0.0 + w0 * u1), m2 * (d2 * a2 + 0.0 * u2)]
    return np.array(f).reshape(n, n)


_EYE: dict[int, np.ndarray] = {}
_EPS = float(np.finfo(float).eps)


def _eye(n: int) -> np.ndarray:
    """The n x n identity, made once (read only)."""
    if n not in _EYE:
        e = np.eye(n)
        e.flags.writeable = False
        _EYE[n] = e
    return _EYE[n]


def transition_matrix(f: np.ndarray, dt: float) -> np.ndarray:
    """``Phi = I + F dt + (F dt)^2/2 + (F dt)^3/6`` (the size of F)."""
    a = f * dt
    a2 = a @ a
    return _eye(len(f)) + a + 0.5 * a2 + (a2 @ a) / 6.0


def _rk4_step(q: Sequence[float], w: Sequence[float], h: float, jf: Sequence[float],
              kf: Sequence[float], hw: Sequence[float], n: Sequence[float]):
    """One RK4 step of (q, w) with held ``h_w`` and torque; unrolled floats (numpy's per-call cost
    dominates at this size, see plant/dynamics.py).  ``jf``, ``kf``: J and J^-1 row-major.
    The flight software's own rigid-body model, kept apart from the truth's (plant/dynamics.py) on
    purpose: the estimator must not share the plant's code or its errors."""
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = jf
    k00, k01, k02, k10, k11, k12, k20, k21, k22 = kf
    hx, hy, hz = hw
    nx, ny, nz = n

    def f(wx, wy, wz, qx, qy, qz, qw):
        lx = j00 * wx + j01 * wy + j02 * wz + hx
        ly = j10 * wx + j11 * wy + j12 * wz + hy
        lz = j20 * wx + j21 * wy + j22 * wz + hz
        rx = nx - (wy * lz - wz * ly)
        ry = ny - (wz * lx - wx * lz)
        rz = nz - (wx * ly - wy * lx)
        return (k00 * rx + k01 * ry + k02 * rz,
                k10 * rx + k11 * ry + k12 * rz,
                k20 * rx + k21 * ry + k22 * rz,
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


def _finite_array(name: str, v, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric with shape {shape}") from None
    if a.shape != shape:
        a = a.reshape(shape) if a.size == math.prod(shape) else None
        if a is None:
            raise ValueError(f"{name} must have shape {shape}, got {np.shape(v)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


# ------------------------------------------------------------------------------------ the filter

@dataclass
class _Inertia:
    j: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    jinv: np.ndarray = field(default_factory=lambda: np.eye(3))
    jf: tuple = ()
    kf: tuple = ()
    jmin: float = 1.0
    diag: tuple | None = None       # (diag J, diag J^-1) when J is diagonal


def _inertia_of(j: np.ndarray, name: str) -> _Inertia:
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
        return _Inertia(j.copy(), jinv, tuple(j.ravel().tolist()), tuple(jinv.ravel().tolist()), min(a, e, i),
                        ((a, e, i), inv))
    if np.max(np.abs(j - j.T)) > 1e-9 * float(np.max(np.abs(j))):
        raise ValueError(f"{name} must be symmetric")
    jmin = float(np.linalg.eigvalsh(j)[0])
    if jmin <= 0.0:
        raise ValueError(f"{name} must be positive definite")
    jinv = np.linalg.inv(j)
    return _Inertia(j.copy(), jinv, tuple(j.ravel().tolist()), tuple(jinv.ravel().tolist()), jmin)


class Ekf:
    """Gyro-less multiplicative EKF on ``(q_bi, w_bi)`` with vector measurements.

    Usage, once per ADCS cycle::

        ekf = Ekf(EkfParams())
        ekf.initialise(q_bi0, w_bi0)                       # or with P0 (6x6)
        ekf.propagate(dt, J, h_wheels_sbc, torque_sbc)     # to the measurement time
        results = ekf.update([VectorMeasurement(b, r, sigma, "mag"), ...])
        ekf.q_bi, ekf.w_bi, ekf.healthy
    """

    def __init__(self, params: EkfParams | None = None) -> None:
        self.params = params if params is not None else EkfParams()
        p = self.params
        self._q = np.array([0.0, 0.0, 0.0, 1.0])
        self._w = np.zeros(3)
        self._b = np.zeros(3)
        self._m = np.zeros(3)
        self._e = np.zeros(3)
        self._torque_states = p.torque_random_walk_nm_sqrt_s > 0.0
        self._dipole_states = p.dipole_random_walk_am2_sqrt_s > 0.0
        self._inertia_states = p.inertia_random_walk_sqrt_s > 0.0
        self._im = 6 + 3 * self._torque_states      # first dipole state (when there are any)
        self._ie = self._im + 3 * self._dipole_states   # first inertia state (when there are any)
        self._n = self._ie + 3 * self._inertia_states
        self._p = np.zeros((self._n, self._n))
        self._initialised = False
        self._inertia = _Inertia()
        self._nis = deque(maxlen=p.nis_window)
        self._nis_clip = p.gate_chi2 if math.isfinite(p.gate_chi2) else math.inf
        sw2, sa2 = p.rate_random_walk_rad_s_sqrt_s ** 2, p.attitude_noise_rad_sqrt_s ** 2
        self._q_coeffs = (sa2, sw2)
        self._qd_cache: dict[tuple, np.ndarray] = {}
        self.rejected_by_gate = 0
        self.accepted_count = 0
        self.update_count = 0
        self.propagate_count = 0
        self.covariance_repairs = 0
        self.iterations_last = 0

    # ------------------------------------------------------------------ state access
    @property
    def initialised(self) -> bool:
        return self._initialised

    @property
    def q_bi(self) -> np.ndarray:
        """Attitude estimate, scalar-last, inertial to body (a copy)."""
        return self._q.copy()

    @property
    def w_bi(self) -> np.ndarray:
        """Body rate estimate relative to inertial, body axes, rad/s (a copy)."""
        return self._w.copy()

    @property
    def P(self) -> np.ndarray:  # noqa: N802 (the usual name)
        """Error covariance (a copy): attitude rad^2 block first, then rate (rad/s)^2, then (with
        torque states) torque N^2 m^2, then (with dipole states) dipole (A m^2)^2, then (with inertia
        states) the moments' relative errors: 6x6 to 15x15."""
        return self._p.copy()

    @property
    def sigma_attitude_axes_rad(self) -> np.ndarray:
        return np.sqrt(np.diag(self._p)[:3])

    @property
    def sigma_rate_axes_rad_s(self) -> np.ndarray:
        return np.sqrt(np.diag(self._p)[3:6])

    @property
    def torque_bias_nm(self) -> np.ndarray:
        """Estimated unmodelled torque, body axes, N m (zero without torque states; a copy)."""
        return self._b.copy()

    @property
    def has_dipole_states(self) -> bool:
        """Built with residual-dipole states: :meth:`propagate` then needs the field."""
        return self._dipole_states

    @property
    def residual_dipole_am2(self) -> np.ndarray:
        """Estimated residual dipole, body axes, A m^2 (zero without dipole states; a copy)."""
        return self._m.copy()

    def unmodelled_torque_nm(self, field_sbc_t: Sequence[float]) -> np.ndarray:
        """The estimated torque beyond the known one in the field ``field_sbc_t`` (T, body axes):
        ``b + m x B`` (N m, body axes)."""
        return self._b + quat.cross3(self._m, np.asarray(field_sbc_t, dtype=float))

    @property
    def has_inertia_states(self) -> bool:
        return self._inertia_states

    @property
    def inertia_error(self) -> np.ndarray:
        """Estimated relative error of each principal moment of the model (zero without inertia
        states; a copy): the body's ``J_ii`` is the model's times ``1 + e_i``."""
        return self._e.copy()

    @property
    def sigma_attitude_rad(self) -> float:
        """RSS attitude 1-sigma, ``sqrt(trace P_att)``, rad."""
        return math.sqrt(max(float(np.trace(self._p[:3, :3])), 0.0))

    @property
    def sigma_rate_rad_s(self) -> float:
        """RSS rate 1-sigma, ``sqrt(trace P_rate)``, rad/s."""
        return math.sqrt(max(float(np.trace(self._p[3:6, 3:6])), 0.0))

    @property
    def nis_mean(self) -> float:
        """Mean per-vector NIS over the window (clipped at the gate); NaN while empty."""
        return sum(self._nis) / len(self._nis) if self._nis else math.nan

    @property
    def health_reason(self) -> str:
        """``"ok"`` or why ``healthy`` is false: ``not_initialised``, ``non_finite_state``,
        ``attitude_covariance``, ``rate_covariance``, ``nis``."""
        p = self.params
        if not self._initialised:
            return "not_initialised"
        if not (np.all(np.isfinite(self._q)) and np.all(np.isfinite(self._w))
                and np.all(np.isfinite(self._p))):
            return "non_finite_state"
        if self.sigma_attitude_rad > p.max_sigma_attitude_rad:
            return "attitude_covariance"
        if self.sigma_rate_rad_s > p.max_sigma_rate_rad_s:
            return "rate_covariance"
        if len(self._nis) >= p.nis_min_samples and self.nis_mean > p.nis_mean_max:
            return "nis"
        return "ok"

    @property
    def healthy(self) -> bool:
        return self.health_reason == "ok"

    # ------------------------------------------------------------------ initialise
    def set_rate_noise(self, rate_random_walk_rad_s_sqrt_s: float) -> None:
        """Change the rate random walk density from the next propagation on (a scheduled process
        noise: larger while slewing and dumping, smaller while pointing quietly)."""
        sw = float(rate_random_walk_rad_s_sqrt_s)
        if not (math.isfinite(sw) and sw > 0):
            raise ValueError(f"rate_random_walk_rad_s_sqrt_s: expected a positive finite number, got {sw!r}")
        self._q_coeffs = (self._q_coeffs[0], sw * sw)

    def initialise(self, q_bi: Sequence[float], w_bi: Sequence[float],
                   P0: np.ndarray | None = None) -> None:  # noqa: N803
        """(Re)start from ``q_bi``, ``w_bi`` (rad/s) and covariance ``P0`` (6x6, or the full size
        with torque, dipole and inertia states, symmetric positive definite; default diagonal from
        the params' initial sigmas; a 6x6 one gets the extra states' initial sigmas).  The torque,
        dipole and inertia estimates restart at zero.  Clears the NIS window."""
        q = _finite_array("q_bi", q_bi, (4,))
        if float(np.linalg.norm(q)) < 1e-12:
            raise ValueError("q_bi must be non-zero")
        w = _finite_array("w_bi", w_bi, (3,))
        p = self.params
        if P0 is None:
            P0 = np.diag([p.initial_sigma_attitude_rad ** 2] * 3 + [p.initial_sigma_rate_rad_s ** 2] * 3)
        if self._n > 6 and np.shape(P0) == (6, 6):
            extra = [p.initial_sigma_torque_nm ** 2] * 3 * self._torque_states \
                + [p.initial_sigma_dipole_am2 ** 2] * 3 * self._dipole_states \
                + [p.initial_sigma_inertia ** 2] * 3 * self._inertia_states
            P0 = np.block([[np.asarray(P0, dtype=float), np.zeros((6, len(extra)))],
                           [np.zeros((len(extra), 6)), np.diag(extra)]])
        P0 = _finite_array("P0", P0, (self._n, self._n))
        if np.max(np.abs(P0 - P0.T)) > 1e-9 * max(float(np.max(np.abs(P0))), 1e-300):
            raise ValueError("P0 must be symmetric")
        if float(np.linalg.eigvalsh(P0)[0]) <= 0.0:
            raise ValueError("P0 must be positive definite")
        self._q = quat.normalise(q)
        self._w = w.copy()
        self._b = np.zeros(3)
        self._m = np.zeros(3)
        self._e = np.zeros(3)
        self._p = P0.copy()
        self._nis.clear()
        self._initialised = True

    # ------------------------------------------------------------------ propagation
    def _set_inertia(self, inertia) -> _Inertia:
        c = self._inertia
        j = np.asarray(inertia, dtype=float)
        if j.shape == (3, 3) and np.array_equal(j, c.j):
            return c
        self._inertia = _inertia_of(_finite_array("inertia", inertia, (3, 3)), "inertia")
        return self._inertia

    def propagate(self, dt: float, inertia: np.ndarray, h_wheels_sbc: Sequence[float],
                  torque_sbc: Sequence[float], field_sbc_t: Sequence[float] | None = None) -> None:
        """Advance state and covariance by ``dt`` (s) with the rigid-body model.

        ``inertia``: whole-spacecraft inertia incl. rotors, kg m^2 (3x3); ``h_wheels_sbc``: wheel
        momentum relative to the body, body axes, N m s; ``torque_sbc``: total known torque on the
        body incl. the wheel-motor reaction ``-dh_w/dt``, N m; ``field_sbc_t``: the geomagnetic
        field in body axes, T (needed with dipole states).  All held over ``dt``.
        """
        if not self._initialised:
            raise RuntimeError("Ekf.propagate before initialise")
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or \
                not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
        c = self._set_inertia(inertia)
        hw = _finite_array("h_wheels_sbc", h_wheels_sbc, (3,))
        tq = _finite_array("torque_sbc", torque_sbc, (3,))
        field_b = None
        if self._dipole_states:
            if field_sbc_t is None:
                raise ValueError("field_sbc_t: the filter has dipole states and needs the field (T, body axes)")
            field_b = _finite_array("field_sbc_t", field_sbc_t, (3,))
            tq = tq + quat.cross3(self._m, field_b)
        p = self.params
        moments = None
        if self._inertia_states:                    # fly the estimated J_e = J + diag(J_ii e_i)
            moments = np.diag(c.j).copy()
            c = _inertia_of(c.j + np.diag(moments * self._e), "inertia with the learnt moment errors")
        wn = float(np.linalg.norm(self._w)) + float(np.linalg.norm(hw)) / c.jmin
        n = max(1, math.ceil(dt / p.max_substep_s - 1e-9),
                math.ceil(wn * dt / p.max_substep_rotation_rad - 1e-9))
        n = min(n, p.max_substeps)
        h = dt / n
        qd = self._process_noise(h)
        tq = tq + self._b
        hw_t, tq_t = tuple(hw.tolist()), tuple(tq.tolist())
        q, w = tuple(self._q.tolist()), tuple(self._w.tolist())
        pm = self._p
        fb = None if field_b is None else tuple(field_b.tolist())
        mo = None if moments is None else tuple(moments.tolist())
        for _ in range(n):
            if c.diag is not None:
                f = _error_dynamics_diagonal(w, c.diag[0], c.diag[1], hw_t, self._n, self._torque_states,
                                             fb, mo, tq_t)
            else:
                f = error_dynamics_matrix(np.array(w), c.j, hw, c.jinv, self._torque_states, field_b, moments, tq)
            phi = transition_matrix(f, h)
            pm = phi @ pm @ phi.T + qd
            q, w = _rk4_step(q, w, h, c.jf, c.kf, hw_t, tq_t)
        self._q = quat.normalise(np.array(q))
        self._w = np.array(w)
        self._p = self._condition(pm)
        self.propagate_count += 1

    def _process_noise(self, h: float) -> np.ndarray:
        """Q over a sub-step ``h`` (module docstring), kept per (h, rate noise): the read-only array."""
        sa2, sw2 = self._q_coeffs
        key = (h, sa2, sw2)
        qd = self._qd_cache.get(key)
        if qd is not None:
            return qd
        p = self.params
        qd = np.zeros((self._n, self._n))
        qaa, qaw, qww = sa2 * h + sw2 * h ** 3 / 3.0, 0.5 * sw2 * h * h, sw2 * h
        for i in range(3):
            qd[i, i] = qaa
            qd[i, i + 3] = qd[i + 3, i] = qaw
            qd[i + 3, i + 3] = qww
            if self._torque_states:
                qd[i + 6, i + 6] = p.torque_random_walk_nm_sqrt_s ** 2 * h
            if self._dipole_states:
                qd[self._im + i, self._im + i] = p.dipole_random_walk_am2_sqrt_s ** 2 * h
            if self._inertia_states:
                qd[self._ie + i, self._ie + i] = p.inertia_random_walk_sqrt_s ** 2 * h
        qd.flags.writeable = False
        if len(self._qd_cache) >= 16:                # bounded: a few step lengths recur
            self._qd_cache.clear()
        self._qd_cache[key] = qd
        return qd

    # ------------------------------------------------------------------ update
    def update(self, measurements: Sequence[VectorMeasurement]) -> list[MeasurementResult]:
        """Gate and fuse any number of vector measurements taken at the current time.

        Returns one :class:`MeasurementResult` per measurement, in order.
        """
        if not self._initialised:
            raise RuntimeError("Ekf.update before initialise")
        m = len(measurements)
        if m == 0:
            return []
        p = self.params
        self.update_count += 1
        refs = np.empty((m, 3))
        meas = np.empty((m, 3))
        r_var = np.empty(m)
        for k, z in enumerate(measurements):
            if not isinstance(z, VectorMeasurement):
                raise TypeError(f"measurements[{k}] must be a VectorMeasurement, got {type(z).__name__}")
            refs[k] = z.r_ref
            meas[k] = z.b_sbc
            s = max(z.sigma_rad, p.measurement_sigma_floor_rad)
            r_var[k] = s * s
        q0, w0, p0 = self._q, self._w, self._p
        paa = p0[:3, :3]

        # prior linearisation of every vector; its diagonal blocks give the per-vector gate
        bp = refs @ quat.to_dcm(q0).T
        y, degenerate = tangent_innovation(meas, bp)
        hs = attitude_jacobians(bp)                               # (m, 3, 3)
        s_blocks = hs @ paa @ hs.transpose(0, 2, 1)
        s_blocks[:, [0, 1, 2], [0, 1, 2]] += r_var[:, None]
        nis = np.einsum("ij,ij->i", y, np.linalg.solve(s_blocks, y[:, :, None])[:, :, 0])
        if degenerate.any():
            nis[degenerate] = math.pi ** 2 / np.trace(s_blocks[degenerate], axis1=1, axis2=2)
        accepted = nis <= p.gate_chi2
        results = []
        for k in range(m):
            v = float(nis[k])
            self._nis.append(min(v, self._nis_clip) if math.isfinite(v) else self._nis_clip)
            results.append(MeasurementResult(bool(accepted[k]), v, y[k].copy(), measurements[k].name))
        n_acc = int(np.count_nonzero(accepted))
        self.rejected_by_gate += m - n_acc
        self.accepted_count += n_acc
        if n_acc == 0:
            self.iterations_last = 0
            return results

        idx = np.flatnonzero(accepted)
        refs_a, meas_a = refs[idx], meas[idx]
        rdiag = np.repeat(r_var[idx], 3)
        ha = hs[idx].reshape(3 * n_acc, 3)                         # attitude columns of H
        ya = y[idx].reshape(-1)
        dx = np.zeros(self._n)
        it = 0
        while True:
            it += 1
            pht = p0[:, :3] @ ha.T                                 # P H^T, (6, 3n)
            s = ha @ pht[:3] + np.diag(rdiag)
            k_gain = np.linalg.solve(s, pht.T).T                   # P H^T S^-1 (S symmetric)
            dx_new = k_gain @ (ya + ha @ dx[:3])
            moved = float(np.linalg.norm(dx_new[:3] - dx[:3]))
            dx = dx_new
            if moved <= p.iteration_threshold_rad or it >= p.max_iterations:
                break
            qi = apply_error(q0, dx[:3])
            bpi = refs_a @ quat.to_dcm(qi).T
            ya = tangent_innovation(meas_a, bpi)[0].reshape(-1)
            ha = attitude_jacobians(bpi).reshape(3 * n_acc, 3)
        self.iterations_last = it
        ikh = np.eye(self._n)
        ikh[:, :3] -= k_gain @ ha
        pn = ikh @ p0 @ ikh.T + (k_gain * rdiag) @ k_gain.T
        self._q = apply_error(q0, dx[:3])
        self._w = w0 + dx[3:6]
        if self._torque_states:
            self._b = self._b + dx[6:9]
        if self._dipole_states:
            self._m = self._m + dx[self._im:self._im + 3]
        if self._inertia_states:
            self._e = np.clip(self._e + dx[self._ie:], -MAX_INERTIA_ERROR, MAX_INERTIA_ERROR)
        self._p = self._condition(pn)
        return results

    # ------------------------------------------------------------------ internals
    def _condition(self, pm: np.ndarray) -> np.ndarray:
        """Symmetrise and floor the eigenvalues (positive definite)."""
        pm = 0.5 * (pm + pm.T)
        floor = self.params.covariance_eigen_floor
        if not np.all(np.isfinite(pm)):
            return pm                        # reported by health_reason; never hidden
        if self._clearly_above_floor(pm, floor):
            return pm
        evals, evecs = np.linalg.eigh(pm)
        if evals[0] < floor:
            self.covariance_repairs += 1
            pm = (evecs * np.maximum(evals, floor)) @ evecs.T
            pm = 0.5 * (pm + pm.T)
        return pm

    @staticmethod
    def _clearly_above_floor(pm: np.ndarray, floor: float) -> bool:
        """True when the smallest eigenvalue of ``pm`` is surely above ``floor``: the Cholesky factor
        of ``pm - c I`` exists with ``c = floor + 2 n (n + 1) eps trace(pm)``, which exceeds the
        backward errors of the factorisation and of ``eigh`` (both ``O(n eps |P|)``, Golub & Van
        Loan 2013, Secs. 4.2.6 and 8.4), so ``eigh`` would find nothing to repair either.  About
        10x cheaper than ``eigh``; when False, ``eigh`` decides."""
        n = len(pm)
        c = floor + 2.0 * n * (n + 1) * _EPS * float(np.trace(pm))
        try:
            np.linalg.cholesky(pm - c * _eye(n))
        except np.linalg.LinAlgError:
            return False
        return True
