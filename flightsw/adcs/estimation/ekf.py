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

Where the parts are (this module: the filter's state and bookkeeping)
    ``ekf_params.py`` the parameters; ``measurement_model.py`` the vectors, innovations and ``H``;
    ``measurement_update.py`` the gate and the iterated update; ``prediction.py`` the sub-steps, with
    ``error_dynamics.py`` (``F``), ``covariance.py`` (``Phi``, the eigenvalue floor),
    ``process_noise.py`` (``Q``) and ``rigid_body_model.py`` (the RK4 step); ``state_layout.py`` the
    optional blocks (and ``MAX_INERTIA_ERROR``); ``nis_monitor.py`` the NIS health; all in
    flightsw/adcs/estimation/.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.covariance import condition
from flightsw.adcs.estimation.ekf_params import EkfParams
from flightsw.adcs.estimation.measurement_model import (
    MeasurementResult,
    VectorMeasurement,
    apply_error,
    stack_measurements,
)
from flightsw.adcs.estimation.measurement_update import iterated_update, prior_nis
from flightsw.adcs.estimation.nis_monitor import NisMonitor
from flightsw.adcs.estimation.prediction import predict
from flightsw.adcs.estimation.process_noise import ProcessNoise
from flightsw.adcs.estimation.rigid_body_model import InertiaForms, inertia_forms
from flightsw.adcs.estimation.state_layout import StateLayout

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
        self._layout = StateLayout.of(p)
        self._set_state(np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros((self._layout.size,) * 2))
        self._initialised = False
        self._inertia = InertiaForms()
        self._nis = NisMonitor(p.nis_window, p.nis_min_samples, p.nis_mean_max, p.gate_chi2)
        self._noise = ProcessNoise(p, self._layout)
        self.rejected_by_gate = 0
        self.accepted_count = 0
        self.update_count = 0
        self.propagate_count = 0
        self.covariance_repairs = 0
        self.iterations_last = 0

    def _set_state(self, q: np.ndarray, w: np.ndarray, pm: np.ndarray) -> None:
        """Attitude, rate and covariance; the torque, dipole and inertia estimates at zero."""
        self._q, self._w, self._p = q, w, pm
        self._b = np.zeros(3)
        self._m = np.zeros(3)
        self._e = np.zeros(3)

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
        return self._layout.dipole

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
        return self._layout.inertia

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
        return self._nis.mean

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
        if self._nis.diverged:
            return "nis"
        return "ok"

    @property
    def healthy(self) -> bool:
        return self.health_reason == "ok"

    # ------------------------------------------------------------------ initialise
    def set_rate_noise(self, rate_random_walk_rad_s_sqrt_s: float) -> None:
        """Change the rate random walk density from the next propagation on (a scheduled process
        noise: larger while slewing and dumping, smaller while pointing quietly)."""
        self._noise.set_rate_noise(rate_random_walk_rad_s_sqrt_s)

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
        p, n = self.params, self._layout.size
        P0 = _finite_array("P0", self._layout.full_covariance(P0, p), (n, n))
        if np.max(np.abs(P0 - P0.T)) > 1e-9 * max(float(np.max(np.abs(P0))), 1e-300):
            raise ValueError("P0 must be symmetric")
        if float(np.linalg.eigvalsh(P0)[0]) <= 0.0:
            raise ValueError("P0 must be positive definite")
        self._set_state(quat.normalise(q), w.copy(), P0.copy())
        self._nis.clear()
        self._initialised = True

    # ------------------------------------------------------------------ propagation
    def _set_inertia(self, inertia) -> InertiaForms:
        c = self._inertia
        j = np.asarray(inertia, dtype=float)
        if j.shape == (3, 3) and np.array_equal(j, c.j):
            return c
        self._inertia = inertia_forms(_finite_array("inertia", inertia, (3, 3)), "inertia")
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
        layout = self._layout
        field_b = None
        if layout.dipole:
            if field_sbc_t is None:
                raise ValueError("field_sbc_t: the filter has dipole states and needs the field (T, body axes)")
            field_b = _finite_array("field_sbc_t", field_sbc_t, (3,))
            tq = tq + quat.cross3(self._m, field_b)
        moments = None
        if layout.inertia:                          # fly the estimated J_e = J + diag(J_ii e_i)
            moments = np.diag(c.j).copy()
            c = inertia_forms(c.j + np.diag(moments * self._e), "inertia with the learnt moment errors")
        self._q, self._w, pm = predict(self._q, self._w, self._p, dt, c, hw, tq + self._b, layout.torque,
                                       field_b, moments, self._noise, self.params)
        self._p = self._condition(pm)
        self.propagate_count += 1

    # ------------------------------------------------------------------ update
    def update(self, measurements: Sequence[VectorMeasurement]) -> list[MeasurementResult]:
        """Gate and fuse any number of vector measurements taken at the current time
        (flightsw/adcs/estimation/measurement_update.py).

        Returns one :class:`MeasurementResult` per measurement, in order.
        """
        if not self._initialised:
            raise RuntimeError("Ekf.update before initialise")
        m = len(measurements)
        if m == 0:
            return []
        p = self.params
        self.update_count += 1
        refs, meas, r_var = stack_measurements(measurements, p.measurement_sigma_floor_rad)
        q0, p0 = self._q, self._p
        nis, y, hs = prior_nis(q0, p0[:3, :3], refs, meas, r_var)
        accepted = nis <= p.gate_chi2
        results = []
        for k in range(m):
            v = float(nis[k])
            self._nis.record(v)
            results.append(MeasurementResult(bool(accepted[k]), v, y[k].copy(), measurements[k].name))
        n_acc = int(np.count_nonzero(accepted))
        self.rejected_by_gate += m - n_acc
        self.accepted_count += n_acc
        if n_acc == 0:
            self.iterations_last = 0
            return results
        idx = np.flatnonzero(accepted)
        dx, pn, self.iterations_last = iterated_update(q0, p0, refs[idx], meas[idx], r_var[idx], hs[idx], y[idx],
                                                       p.iteration_threshold_rad, p.max_iterations)
        self._q = apply_error(q0, dx[:3])
        self._w = self._w + dx[3:6]
        self._b, self._m, self._e = self._layout.corrected(self._b, self._m, self._e, dx)
        self._p = self._condition(pn)
        return results

    def _condition(self, pm: np.ndarray) -> np.ndarray:
        """Symmetrised, eigenvalues floored (flightsw/adcs/estimation/covariance.py); counts the repairs."""
        pm, repaired = condition(pm, self.params.covariance_eigen_floor)
        self.covariance_repairs += repaired
        return pm
