"""Rigid spacecraft with three reaction wheels (a gyrostat): attitude dynamics and kinematics.

Quaternion convention (used by every function here)
    Scalar last, ``q = [x, y, z, w] = [e sin(phi/2), cos(phi/2)]``, the attitude of the body
    frame (SBC) relative to the inertial frame, written ``q_bi``.  Its direction cosine matrix
    ``A(q)`` maps inertial components to body components, ``v_sbc = A(q_bi) v_i``, with
    ``A(q) = (w^2 - |e|^2) I + 2 e e^T - 2 w [e x]`` (Markley & Crassidis, "Fundamentals of
    Spacecraft Attitude Determination and Control", 2014, Ch. 2).  The product is theirs
    (Shuster's order), ``A(p (x) q) = A(p) A(q)``, so ``q_ci = q_cb (x) q_bi``.  The same four
    numbers read as a Hamilton quaternion ``[w, x, y, z]`` rotate body vectors into the
    inertial frame (``A = R_hamilton^T``).

State
    ``q_bi`` (inertial to body), ``w_bi_sbc`` body rate relative to inertial in body axes (rad/s),
    ``wheel_speed_rad_s`` rotor speeds relative to the body, ``wheel_angle_rad`` rotor angles
    relative to the body, wrapped to [0, 2 pi).

Equations (Markley & Crassidis Ch. 3, spacecraft with momentum wheels; Hughes, "Spacecraft
Attitude Dynamics", gyrostat chapter; Wie, "Space Vehicle Dynamics and Control", rigid body
with reaction wheels).  ``J`` is the inertia of the whole spacecraft including the rotors (what a
mass-properties measurement gives; the thesis' ``Izz``), a full symmetric tensor: its products of
inertia (plant/spacecraft.py ``SpacecraftParams.inertia_tensor`` for the sign convention) enter every
product below, so Euler's equation is the general one, not three principal-axis equations; wheel ``i`` has spin axis ``a_i``
(body frame, column ``i`` of ``A``), axial inertia ``Iw_i``, relative speed ``Omega_i`` and
motor torque ``tau_i`` (on the rotor, about ``a_i``, positive accelerates it).  With the
rotors' absolute axial momenta ``h_i = Iw_i (Omega_i + a_i . w)``::

    H_sbc   = J w + A Iw Omega = J_eff w + A h,          J_eff = J - sum_i Iw_i a_i a_i^T
    dh_i/dt = tau_i                                      (rotor, about its axis)
    J_eff dw/dt = tau_ext - A tau - w x (J_eff w + A h)  (body, Euler's equation)
    Iw_i dOmega_i/dt = tau_i - Iw_i a_i . dw/dt          (equivalently)
    dq/dt   = 1/2 [w; 0] (x) q = 1/2 [q_w w - w x e; -w . e]
    dtheta_i/dt = Omega_i

Integration: fixed-step classical RK4 in ``(w, q)``.  Because ``tau_i`` is held over a step,
``h_i`` is integrated exactly (linear in time) and the wheel angle by the RK4 quadrature of
``Omega_i``; the quaternion is normalised after each step.  The per-step arithmetic is plain
Python floats on unrolled 3-vectors: measured on this machine (CPython 3.11, numpy 2.4) about
6 us per step (7 us with a torque callback) against about 170 us for the same RK4 written with
numpy 3-vector operations, whose per-call overhead (about 1-5 us per small-array operation, more
for ``np.cross``) dominates at this size.

Wheel forcing (imbalance, ripple: :class:`plant.wheel_disturbances.WheelDisturbanceConfig`),
two ways, chosen by ``resolve_wheel_forcing``:

* resolved (jitter studies, the default here): a step is split so that one sub-step covers at
  most ``max_wheel_angle_per_substep_rad`` of the forcing phase of the fastest wheel (its angle
  for imbalance, ``p`` times its angle for ripple, thesis, docs/reference.md: 0.4 rad, about 1 ms at
  418.8 rad/s), and the forcing is evaluated at each RK4 stage (state ``(w, q, h, theta)``);
* step mean (the mission: 1 ms sub-steps would cost it about 50x): each forcing term, a vector
  rotating with phase ``phi`` (``theta``, or ``p theta`` for ripple), is held over the step at
  its exact mean for a linear phase advance ``D = Omega_mid h``,
  ``sinc(D/2) * F(phi0 + D/2)`` (:func:`plant.wheel_disturbances.rotating_mean_factor`).
  The body then receives each step the forcing's exact impulse, so the body rate at every step
  boundary (where the plant samples it) carries the jitter to first order; what is not
  resolved is the waveform inside a step (an attitude excursion of ``a/Omega^2``, 0.01 arcsec
  for the thesis' static term).

With forcing disabled there are no sub-steps.

Rotor state: this class is its one owner (the motor models in plant/devices/wheel.py give
torques only).  ``wheel_angle_at(i, t)`` gives a rotor's angle inside the last step, the
cubic Hermite through the step's end angles and speeds, for the 5 ms encoder frames.  With
``body_held`` (a wheel test stand) the body does not move and only the rotors are integrated,
``Iw dOmega/dt = tau`` with the held torque (exact in speed, constant acceleration in angle).

Default step 0.05 s: torque-free with 2 deg/s per axis and wheels at 300-600 rad/s, the drift
over one orbit (5671 s) of the inertial angular momentum is at most 9e-11 relative and of the
kinetic energy 4e-14 (test_dynamics.py checks < 1e-9).  At 0.1 s the momentum drift is 7e-10,
too close to 1e-9 to keep as the default; at 0.2 s it is 2e-8.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

from bus.checks import is_finite_real
from plant.wheel_disturbances import (
    ROTOR_INERTIA_KG_M2,
    WHEEL_LEVER_ARM_M,
    WheelDisturbanceConfig,
    dynamic_imbalance_torque_sbc,
    rotating_mean_factor,
    static_imbalance_torque_sbc,
    transverse_basis,
)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
#: ``fn(t_s, q_bi, w_bi_sbc) -> torque_ext_sbc_nm``, evaluated at each RK4 stage.
TorqueFn = Callable[[float, Quat, Vec3], Sequence[float]]

# Body inertia, docs/reference.md: diag(0.40, 0.45, 0.30) kg m^2 (Izz from the thesis' jitter numbers,
# Ixx and Iyy assumed), whole spacecraft including rotors.
INERTIA_SBC_KGM2: Mat3 = ((0.40, 0.0, 0.0), (0.0, 0.45, 0.0), (0.0, 0.0, 0.30))
# RW-0.06 rotor inertia, thesis Sec. 3.7.1 (seed), defined in plant/wheel_disturbances.py; the
# mission passes the scenario's [wheel] rotor_inertia_kg_m2 instead (plant/spacecraft.py).
WHEEL_INERTIA_KGM2: float = ROTOR_INERTIA_KG_M2
# Wheels along body X, Y, Z (seed: three reaction wheels); row i is wheel i's spin axis.
WHEEL_AXES_SBC: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
# Wheel positions from the centre of mass [assumed]: each axis offset Dw = 0.1 m (the thesis'
# worst case) from the parallel body axis, towards the wheel's transverse u axis (Y, Z, X).
def wheel_positions_sbc_m(lever_arm_m: float) -> Mat3:
    """Wheel positions for the X, Y, Z wheels with each axis offset ``Dw`` towards its u axis, m."""
    d = float(lever_arm_m)
    return ((0.0, d, 0.0), (0.0, 0.0, d), (d, 0.0, 0.0))


WHEEL_POSITIONS_SBC_M: Mat3 = wheel_positions_sbc_m(WHEEL_LEVER_ARM_M)
# Default integration step [chosen]: a multiple of the 5 ms base tick that meets the
# conservation requirement (< 1e-9 over an orbit) with margin.
DEFAULT_STEP_S: float = 0.05
# Imbalance sub-step limit, docs/reference.md physics notes: about 0.4 rad of wheel rotation.
MAX_WHEEL_ANGLE_PER_SUBSTEP_RAD: float = 0.4
TWO_PI: float = 2.0 * math.pi


# ----------------------------------------------------------------------------- quaternions

def quat_multiply(p: Sequence[float], q: Sequence[float]) -> Quat:
    """``p (x) q`` (Markley & Crassidis Ch. 2, scalar last): ``A(p (x) q) = A(p) A(q)``.

    ``[p_w q_v + q_w p_v - p_v x q_v; p_w q_w - p_v . q_v]``.
    """
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + qw * px - (py * qz - pz * qy),
            pw * qy + qw * py - (pz * qx - px * qz),
            pw * qz + qw * pz - (px * qy - py * qx),
            pw * qw - (px * qx + py * qy + pz * qz))


def quat_conjugate(q: Sequence[float]) -> Quat:
    """Inverse of a unit quaternion, ``[-e, w]``: ``A(q*) = A(q)^T``."""
    return (-q[0], -q[1], -q[2], q[3])


def quat_normalise(q: Sequence[float]) -> Quat:
    """``q / |q|``; raises ValueError for a zero or non-finite quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"quaternion must be finite and non-zero, got {tuple(q)!r}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_from_axis_angle(axis: Sequence[float], angle_rad: float) -> Quat:
    """``[e sin(phi/2), cos(phi/2)]``: a frame rotated by ``phi`` about ``e`` from the reference."""
    ex, ey, ez = axis
    n = math.sqrt(ex * ex + ey * ey + ez * ez)
    s = math.sin(0.5 * angle_rad) / n
    return (ex * s, ey * s, ez * s, math.cos(0.5 * angle_rad))


def quat_to_dcm(q: Sequence[float]) -> Mat3:
    """Attitude matrix ``A(q)`` (rows), ``v_b = A v_i`` (Markley & Crassidis Ch. 2)."""
    x, y, z, w = q
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, xz, yz, xw, yw, zw = x * y, x * z, y * z, x * w, y * w, z * w
    return ((ww + xx - yy - zz, 2.0 * (xy + zw), 2.0 * (xz - yw)),
            (2.0 * (xy - zw), ww - xx + yy - zz, 2.0 * (yz + xw)),
            (2.0 * (xz + yw), 2.0 * (yz - xw), ww - xx - yy + zz))


def dcm_to_quat(a: Sequence[Sequence[float]]) -> Quat:
    """Quaternion of an attitude matrix, ``w >= 0`` (Shepperd's method, as in Markley & Crassidis Ch. 2)."""
    a00, a01, a02 = a[0]
    a10, a11, a12 = a[1]
    a20, a21, a22 = a[2]
    tr = a00 + a11 + a22
    k = max(range(4), key=lambda i: (a00, a11, a22, tr)[i])
    if k == 3:
        x, y, z, w = a12 - a21, a20 - a02, a01 - a10, 1.0 + tr
    elif k == 0:
        x, y, z, w = 1.0 + 2.0 * a00 - tr, a01 + a10, a02 + a20, a12 - a21
    elif k == 1:
        x, y, z, w = a10 + a01, 1.0 + 2.0 * a11 - tr, a12 + a21, a20 - a02
    else:
        x, y, z, w = a20 + a02, a21 + a12, 1.0 + 2.0 * a22 - tr, a01 - a10
    q = quat_normalise((x, y, z, w))
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def mat_vec(m: Sequence[Sequence[float]], v: Sequence[float]) -> Vec3:
    """``m v`` for a 3x3 matrix given by rows."""
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def mat_t_vec(m: Sequence[Sequence[float]], v: Sequence[float]) -> Vec3:
    """``m^T v`` for a 3x3 matrix given by rows."""
    return (m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2])


def _inv3(m: Sequence[Sequence[float]]) -> Mat3:
    (a, b, c), (d, e, f), (g, h, i) = m
    c00, c01, c02 = e * i - f * h, c * h - b * i, b * f - c * e
    c10, c11, c12 = f * g - d * i, a * i - c * g, c * d - a * f
    c20, c21, c22 = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * c00 + b * c10 + c * c20
    return ((c00 / det, c01 / det, c02 / det), (c10 / det, c11 / det, c12 / det),
            (c20 / det, c21 / det, c22 / det))


# ----------------------------------------------------------------------------- parameters

@dataclass(frozen=True)
class GyrostatParameters:
    """Mass properties, wheel geometry and integration settings (SI units, body frame)."""

    inertia_sbc_kgm2: Mat3 = INERTIA_SBC_KGM2
    wheel_axes_sbc: Mat3 = WHEEL_AXES_SBC
    wheel_inertia_kgm2: tuple[float, float, float] = (WHEEL_INERTIA_KGM2,) * 3
    wheel_positions_sbc_m: Mat3 = WHEEL_POSITIONS_SBC_M
    step_s: float = DEFAULT_STEP_S
    max_wheel_angle_per_substep_rad: float = MAX_WHEEL_ANGLE_PER_SUBSTEP_RAD
    wheel_disturbances: WheelDisturbanceConfig = field(default_factory=WheelDisturbanceConfig)
    resolve_wheel_forcing: bool = True      # False: step-mean forcing (module docstring)
    body_held: bool = False                 # a test stand: only the rotors move

    def __post_init__(self) -> None:
        j = _mat3("inertia_sbc_kgm2", self.inertia_sbc_kgm2)
        for r in range(3):
            for c in range(3):
                if abs(j[r][c] - j[c][r]) > 1e-12 * (abs(j[r][c]) + abs(j[c][r]) + 1e-30):
                    raise ValueError("inertia_sbc_kgm2 must be symmetric")
        if not _positive_definite(j):
            raise ValueError(f"inertia_sbc_kgm2 must be positive definite, got {j!r}")
        axes = _mat3("wheel_axes_sbc", self.wheel_axes_sbc)
        for row in axes:
            if abs(math.sqrt(sum(x * x for x in row)) - 1.0) > 1e-9:
                raise ValueError(f"wheel_axes_sbc rows must be unit vectors, got {row!r}")
        iw = self.wheel_inertia_kgm2
        if len(iw) != 3 or not all(math.isfinite(float(x)) and float(x) > 0.0 for x in iw):
            raise ValueError(f"wheel_inertia_kgm2 must be three positive numbers, got {iw!r}")
        _mat3("wheel_positions_sbc_m", self.wheel_positions_sbc_m)
        for name in ("step_s", "max_wheel_angle_per_substep_rad"):
            v = getattr(self, name)
            if not is_finite_real(v, 0.0, lo_open=True):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if not _positive_definite(self.effective_inertia_sbc_kgm2()):
            raise ValueError("inertia_sbc_kgm2 minus the rotors' axial inertia is not positive definite")

    def effective_inertia_sbc_kgm2(self) -> Mat3:
        """``J_eff = J - sum_i Iw_i a_i a_i^T``: the inertia the body rate sees (rotors free)."""
        j = [list(map(float, r)) for r in self.inertia_sbc_kgm2]
        for a, iw in zip(self.wheel_axes_sbc, self.wheel_inertia_kgm2):
            for r in range(3):
                for c in range(3):
                    j[r][c] -= iw * a[r] * a[c]
        return tuple(tuple(r) for r in j)  # type: ignore[return-value]


def _mat3(name: str, m: Sequence[Sequence[float]]) -> Mat3:
    try:
        rows = tuple(tuple(float(x) for x in r) for r in m)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 3x3 matrix of numbers, got {m!r}") from None
    if len(rows) != 3 or any(len(r) != 3 for r in rows) or \
            not all(math.isfinite(x) for r in rows for x in r):
        raise ValueError(f"{name} must be a finite 3x3 matrix, got {m!r}")
    return rows  # type: ignore[return-value]


def _positive_definite(m: Sequence[Sequence[float]]) -> bool:
    d1 = m[0][0]
    d2 = m[0][0] * m[1][1] - m[0][1] * m[1][0]
    d3 = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
          - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
          + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    return d1 > 0.0 and d2 > 0.0 and d3 > 0.0


# ----------------------------------------------------------------------------- gyrostat

class Gyrostat:
    """Rigid body with three reaction wheels, integrated with fixed-step RK4.

    The state lives in plain attributes (lists of floats) that callers may read and set:
    ``q_bi`` [x, y, z, w], ``w_bi_sbc`` rad/s, ``wheel_speed_rad_s`` (relative to body),
    ``wheel_angle_rad`` (wrapped), ``t_s``.
    """

    def __init__(self, params: GyrostatParameters | None = None, *,
                 q_bi: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                 w_bi_sbc: Sequence[float] = (0.0, 0.0, 0.0),
                 wheel_speed_rad_s: Sequence[float] = (0.0, 0.0, 0.0),
                 wheel_angle_rad: Sequence[float] = (0.0, 0.0, 0.0),
                 t_s: float = 0.0, compiled: bool | None = None) -> None:
        """``compiled``: step with the C twin (plant/c/gyrostat.c, the same bits) where it applies
        (no resolved forcing, no torque callback): True requires it, None uses it when it builds and
        the body is free (a held body's Python step costs less than the crossing into C)."""
        self.params = params if params is not None else GyrostatParameters()
        p = self.params
        self.q_bi = list(quat_normalise(q_bi))
        self.w_bi_sbc = [float(x) for x in w_bi_sbc]
        self.wheel_speed_rad_s = [float(x) for x in wheel_speed_rad_s]
        self.wheel_angle_rad = [float(x) % TWO_PI for x in wheel_angle_rad]
        self.t_s = float(t_s)
        for name in ("w_bi_sbc", "wheel_speed_rad_s", "wheel_angle_rad"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"{name} must be three finite numbers, got {v!r}")
        self._jeff: Mat3 = p.effective_inertia_sbc_kgm2()
        self._jeff_flat = tuple(x for r in self._jeff for x in r)
        self._kinv: Mat3 = _inv3(self._jeff)
        self._kinv_flat = tuple(x for r in self._kinv for x in r)
        self._axes: Mat3 = tuple(tuple(float(x) for x in r) for r in p.wheel_axes_sbc)  # type: ignore
        self._axes_flat = tuple(x for r in self._axes for x in r)
        self._iw: Vec3 = tuple(float(x) for x in p.wheel_inertia_kgm2)  # type: ignore[assignment]
        self._basis = [transverse_basis(a) for a in self._axes]
        self._pos: Mat3 = tuple(tuple(float(x) for x in r) for r in p.wheel_positions_sbc_m)  # type: ignore
        self.substeps_last = 1
        self._c = self._compiled_step(compiled)
        # the last step, for wheel_angle_at: start time, length, start angles and speeds,
        # unwrapped angle advances, end speeds
        self._seg_t0 = self.t_s
        self._seg_h = 0.0
        self._seg_th0 = list(self.wheel_angle_rad)
        self._seg_om0 = list(self.wheel_speed_rad_s)
        self._seg_dth = [0.0, 0.0, 0.0]
        self._seg_om1 = list(self.wheel_speed_rad_s)

    def _compiled_step(self, compiled: bool | None):
        p = self.params
        if compiled is False or (compiled is None and p.body_held):    # held body: Python's step is cheaper
            return None
        if not p.body_held and p.wheel_disturbances.imbalance_enabled and p.resolve_wheel_forcing:
            if compiled:
                raise ValueError("the C gyrostat steps at the step mean only: resolve_wheel_forcing needs "
                                 "the Python step (compiled=False or None)")
            return None
        from plant import c as twins          # not at import: the library builds on first use
        if compiled is None and twins.available() is not None:
            return None
        return twins.GyrostatC(self._jeff, self._kinv, self._axes, self._iw, self._basis, self._pos,
                               p.wheel_disturbances, p.body_held)

    @property
    def compiled(self) -> bool:
        """True when :meth:`step` runs the C twin (for calls without ``torque_ext_fn``)."""
        return self._c is not None

    # --------------------------------------------------------------- derived quantities
    def wheel_axial_momentum_nms(self) -> Vec3:
        """Rotors' absolute axial momenta ``h_i = Iw_i (Omega_i + a_i . w)``, N m s."""
        w = self.w_bi_sbc
        return tuple(iw * (om + a[0] * w[0] + a[1] * w[1] + a[2] * w[2])  # type: ignore[return-value]
                     for iw, om, a in zip(self._iw, self.wheel_speed_rad_s, self._axes))

    def wheel_momentum_sbc(self) -> Vec3:
        """Wheels' momentum relative to the body, ``A Iw Omega``, body frame, N m s."""
        h = [iw * om for iw, om in zip(self._iw, self.wheel_speed_rad_s)]
        return mat_t_vec(self._axes, h)

    def angular_momentum_sbc(self) -> Vec3:
        """Total angular momentum ``J w + A Iw Omega`` in body axes, N m s."""
        jw = mat_vec(self.params.inertia_sbc_kgm2, self.w_bi_sbc)
        hw = self.wheel_momentum_sbc()
        return (jw[0] + hw[0], jw[1] + hw[1], jw[2] + hw[2])

    def angular_momentum_inertial(self) -> Vec3:
        """Total angular momentum in inertial axes, ``A(q)^T H_sbc``, N m s."""
        return mat_t_vec(quat_to_dcm(self.q_bi), self.angular_momentum_sbc())

    def kinetic_energy_j(self) -> float:
        """``1/2 w^T J_eff w + sum_i h_i^2 / (2 Iw_i)``, J."""
        w = self.w_bi_sbc
        jw = mat_vec(self._jeff, w)
        t = 0.5 * (w[0] * jw[0] + w[1] * jw[1] + w[2] * jw[2])
        return t + sum(0.5 * h * h / iw for h, iw in zip(self.wheel_axial_momentum_nms(), self._iw))

    def dcm_bi(self) -> Mat3:
        """Inertial-to-body direction cosine matrix of the current attitude."""
        return quat_to_dcm(self.q_bi)

    def wheel_angle_at(self, i: int, t_s: float) -> float:
        """Rotor ``i``'s angle relative to the body at ``t_s`` inside the last step, rad in [0, 2 pi).

        Cubic Hermite through the step's start and end (angle, speed): with ``s = (t - t0)/h``,
        ``theta = theta0 + (3 s^2 - 2 s^3) D + h ((s^3 - 2 s^2 + s) Omega0 + (s^3 - s^2) Omega1)``,
        ``D`` the step's angle advance; exact for constant acceleration, continuous across steps.
        Times outside the step are clamped to it.
        """
        h = self._seg_h
        if h <= 0.0:
            return self.wheel_angle_rad[i]
        s = (t_s - self._seg_t0) / h
        s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
        s2 = s * s
        s3 = s2 * s
        th = (self._seg_th0[i] + (3.0 * s2 - 2.0 * s3) * self._seg_dth[i]
              + h * ((s3 - 2.0 * s2 + s) * self._seg_om0[i] + (s3 - s2) * self._seg_om1[i]))
        return th % TWO_PI

    def substeps_for(self, dt_s: float, motor_torque_nm: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        """Number of RK4 sub-steps a step of ``dt_s`` takes (1 unless resolved forcing is enabled)."""
        cfg = self.params.wheel_disturbances
        if not cfg.imbalance_enabled or not self.params.resolve_wheel_forcing or self.params.body_held:
            return 1
        mult = cfg.motor_poles if cfg.torque_ripple_enabled and cfg.motor_poles > 1 else 1
        top = 0.0
        for om, tau, iw in zip(self.wheel_speed_rad_s, motor_torque_nm, self._iw):
            top = max(top, abs(om) + abs(tau) * dt_s / iw)
        phase = mult * top * dt_s
        return max(1, math.ceil(phase / self.params.max_wheel_angle_per_substep_rad - 1e-12))

    # --------------------------------------------------------------- integration
    def step(self, motor_torque_nm: Sequence[float] = (0.0, 0.0, 0.0),
             torque_ext_sbc_nm: Sequence[float] = (0.0, 0.0, 0.0),
             dt_s: float | None = None, torque_ext_fn: TorqueFn | None = None) -> None:
        """Advance the state by ``dt_s`` (default ``params.step_s``).

        ``motor_torque_nm[i]``: net motor torque on rotor ``i`` about its spin axis, held over
        the step.  ``torque_ext_sbc_nm``: external torque held over the step, body frame;
        ``torque_ext_fn(t_s, q_bi, w_bi_sbc)``, if given, is added at each RK4 stage.
        """
        h = self.params.step_s if dt_s is None else float(dt_s)
        if self._c is not None and torque_ext_fn is None:
            self.substeps_last = 1
            self._c.step(self, motor_torque_nm, torque_ext_sbc_nm, h)
            return
        p = self.params
        th0, om0, t0 = list(self.wheel_angle_rad), list(self.wheel_speed_rad_s), self.t_s
        n = self.substeps_for(h, motor_torque_nm)
        self.substeps_last = n
        if p.body_held:
            self._step_rotors_body_held(motor_torque_nm, h)
        elif not p.wheel_disturbances.imbalance_enabled:
            self._step_rk4(motor_torque_nm, torque_ext_sbc_nm, h, torque_ext_fn)
        elif not p.resolve_wheel_forcing:
            tau_m, tau_e = self.step_mean_forcing(motor_torque_nm, torque_ext_sbc_nm, h)
            self._step_rk4(tau_m, tau_e, h, torque_ext_fn)
        else:
            hs = h / n
            for _ in range(n):
                self._step_forced(motor_torque_nm, torque_ext_sbc_nm, hs, torque_ext_fn)
        om1 = self.wheel_speed_rad_s
        self._seg_t0, self._seg_h, self._seg_th0, self._seg_om0 = t0, h, th0, om0
        self._seg_om1 = list(om1)
        for i in range(3):
            guess = 0.5 * (om0[i] + om1[i]) * h      # the advance, unwrapped near the trapezoid
            d = (self.wheel_angle_rad[i] - th0[i] - guess + math.pi) % TWO_PI - math.pi
            self._seg_dth[i] = guess + d

    def step_mean_forcing(self, motor_torque_nm: Sequence[float], torque_ext_sbc_nm: Sequence[float],
                          h: float) -> tuple[list[float], list[float]]:
        """Motor and external torques with the wheel forcing added at its step mean, N m.

        Per wheel, with the held motor torque: ``Omega_mid = Omega0 + tau h / (2 Iw)``, phase
        advance ``D = Omega_mid h``, mid phase ``theta_mid = theta0 + D/2``; static and dynamic
        imbalance torques at ``(Omega_mid, theta_mid)`` times ``sinc(D/2)`` join the external
        torque, ripple ``A sin(p theta_mid + phi) sinc(p D/2)`` joins the motor torque (the rotor
        gets it, the body its reaction).  ``A`` is :meth:`WheelDisturbanceConfig.ripple_amplitude_nm`.
        """
        cfg = self.params.wheel_disturbances
        ex, ey, ez = (float(x) for x in torque_ext_sbc_nm)
        tau_m = [float(x) for x in motor_torque_nm]
        for i in range(3):
            om_mid = self.wheel_speed_rad_s[i] + 0.5 * tau_m[i] * h / self._iw[i]
            adv = om_mid * h
            th_mid = self.wheel_angle_rad[i] + 0.5 * adv
            u, v = self._basis[i]
            f = rotating_mean_factor(adv)
            if cfg.static_imbalance_enabled:
                d = static_imbalance_torque_sbc(cfg.static_imbalance_kgm, om_mid, th_mid, u, v, self._pos[i])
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

    def _step_rotors_body_held(self, tau_m: Sequence[float], h: float) -> None:
        """Test stand: the body held (``w = 0``), ``Iw dOmega/dt = tau`` with ``tau`` held over ``h``."""
        for i in range(3):
            om0 = self.wheel_speed_rad_s[i]
            acc = float(tau_m[i]) / self._iw[i]
            self.wheel_speed_rad_s[i] = om0 + acc * h
            self.wheel_angle_rad[i] = (self.wheel_angle_rad[i] + om0 * h + 0.5 * acc * h * h) % TWO_PI
        self.t_s += h

    def run(self, duration_s: float, motor_torque_nm: Sequence[float] = (0.0, 0.0, 0.0),
            torque_ext_sbc_nm: Sequence[float] = (0.0, 0.0, 0.0),
            dt_s: float | None = None, torque_ext_fn: TorqueFn | None = None) -> None:
        """Repeated :meth:`step` with constant inputs over ``duration_s`` (a whole number of steps)."""
        h = self.params.step_s if dt_s is None else float(dt_s)
        for _ in range(round(duration_s / h)):
            self.step(motor_torque_nm, torque_ext_sbc_nm, h, torque_ext_fn)

    def _step_rk4(self, tau_m: Sequence[float], tau_e: Sequence[float], h: float,
                  fn: TorqueFn | None) -> None:
        """One RK4 step in (w, q) with exact rotor momenta; no imbalance forcing. The truth's
        equations: the OBC's estimator has its own model (flightsw/adcs/estimation/ekf.py) on purpose."""
        j00, j01, j02, j10, j11, j12, j20, j21, j22 = self._jeff_flat
        k00, k01, k02, k10, k11, k12, k20, k21, k22 = self._kinv_flat
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = self._axes_flat
        i0, i1, i2 = self._iw
        wx, wy, wz = self.w_bi_sbc
        qx, qy, qz, qw = self.q_bi
        o0, o1, o2 = self.wheel_speed_rad_s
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
        t = self.t_s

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
        self.q_bi = [qx * inv, qy * inv, qz * inv, qw * inv]
        self.w_bi_sbc = [nwx, nwy, nwz]
        # integral of w over the step by the same RK4 weights (the wheel-angle quadrature)
        sx = h6 * (wx + 2.0 * (w2x + w3x) + w4x)
        sy = h6 * (wy + 2.0 * (w2y + w3y) + w4y)
        sz = h6 * (wz + 2.0 * (w2z + w3z) + w4z)
        h0n, h1n, h2n = h0 + h * t0, h1 + h * t1, h2 + h * t2
        self.wheel_speed_rad_s = [h0n / i0 - (a00 * nwx + a01 * nwy + a02 * nwz),
                                  h1n / i1 - (a10 * nwx + a11 * nwy + a12 * nwz),
                                  h2n / i2 - (a20 * nwx + a21 * nwy + a22 * nwz)]
        th = self.wheel_angle_rad
        hh2 = h * hh
        self.wheel_angle_rad = [
            (th[0] + (h * h0 + hh2 * t0) / i0 - (a00 * sx + a01 * sy + a02 * sz)) % TWO_PI,
            (th[1] + (h * h1 + hh2 * t1) / i1 - (a10 * sx + a11 * sy + a12 * sz)) % TWO_PI,
            (th[2] + (h * h2 + hh2 * t2) / i2 - (a20 * sx + a21 * sy + a22 * sz)) % TWO_PI]
        self.t_s = t + h

    def _step_forced(self, tau_m: Sequence[float], tau_e: Sequence[float], h: float,
                     fn: TorqueFn | None) -> None:
        """One RK4 sub-step in (w, q, h, theta) with imbalance and ripple forcing per stage."""
        cfg = self.params.wheel_disturbances
        jeff, kinv, axes, iw = self._jeff, self._kinv, self._axes, self._iw
        basis, pos = self._basis, self._pos
        use_s, use_d, use_r = (cfg.static_imbalance_enabled, cfg.dynamic_imbalance_enabled,
                               cfg.torque_ripple_enabled)
        amp = [cfg.ripple_amplitude_nm(x) for x in tau_m]
        w = self.w_bi_sbc
        y0 = list(w) + list(self.q_bi) + list(self.wheel_axial_momentum_nms()) \
            + list(self.wheel_angle_rad)
        t0 = self.t_s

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
        self.w_bi_sbc = [wx, wy, wz]
        self.q_bi = list(quat_normalise(y[3:7]))
        self.wheel_speed_rad_s = [y[7 + i] / iw[i] - (axes[i][0] * wx + axes[i][1] * wy
                                                       + axes[i][2] * wz) for i in range(3)]
        self.wheel_angle_rad = [a % TWO_PI for a in y[10:13]]
        self.t_s = t0 + h


__all__ = [
    "INERTIA_SBC_KGM2", "WHEEL_INERTIA_KGM2", "WHEEL_AXES_SBC", "WHEEL_POSITIONS_SBC_M",
    "DEFAULT_STEP_S", "MAX_WHEEL_ANGLE_PER_SUBSTEP_RAD", "wheel_positions_sbc_m",
    "quat_multiply", "quat_conjugate", "quat_normalise", "quat_from_axis_angle", "quat_to_dcm",
    "dcm_to_quat", "mat_vec", "mat_t_vec", "GyrostatParameters", "Gyrostat",
]
