"""Rigid spacecraft with three reaction wheels (a gyrostat): attitude dynamics and kinematics.

Quaternion convention (plant/quaternion.py, the plant's attitude algebra)
    Scalar last, ``q = [x, y, z, w] = [e sin(phi/2), cos(phi/2)]``, the attitude of the body
    frame (SBC) relative to the inertial frame, written ``q_bi``; ``v_sbc = A(q_bi) v_i`` and
    ``A(p (x) q) = A(p) A(q)`` (Markley & Crassidis, "Fundamentals of Spacecraft Attitude
    Determination and Control", 2014, Ch. 2).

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
from typing import TYPE_CHECKING, Sequence

from bus.checks import is_finite_real
from plant.gyrostat_coefficients import GyrostatCoefficients
from plant.gyrostat_rk4 import TorqueFn, step_body_held, step_forced, step_free
from plant.quaternion import Mat3, Vec3, mat_t_vec, mat_vec, quat_normalise, quat_to_dcm
from plant.rotor_segment import RotorSegment
from plant.wheel_disturbances import ROTOR_INERTIA_KG_M2, WHEEL_LEVER_ARM_M, WheelDisturbanceConfig
from plant.wheel_forcing import resolved_substeps, step_mean_forcing

if TYPE_CHECKING:
    from plant.c import GyrostatC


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
    ``wheel_angle_rad`` (wrapped), ``t_s``.  The steps are plant/gyrostat_rk4.py's, the wheel
    forcing plant/wheel_forcing.py's, the rotor angles inside the last step ``segment``'s
    (plant/rotor_segment.py); ``coefficients`` are the constants they all read.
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
        self.q_bi = list(quat_normalise(q_bi))
        self.w_bi_sbc = [float(x) for x in w_bi_sbc]
        self.wheel_speed_rad_s = [float(x) for x in wheel_speed_rad_s]
        self.wheel_angle_rad = [float(x) % math.tau for x in wheel_angle_rad]
        self.t_s = float(t_s)
        for name in ("w_bi_sbc", "wheel_speed_rad_s", "wheel_angle_rad"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"{name} must be three finite numbers, got {v!r}")
        p = self.params
        self.coefficients = GyrostatCoefficients.of(p.effective_inertia_sbc_kgm2(), p.wheel_axes_sbc,
                                                    p.wheel_inertia_kgm2, p.wheel_positions_sbc_m)
        self.substeps_last = 1
        self._c = self._compiled_step(compiled)
        self.segment = RotorSegment(self.t_s, self.wheel_angle_rad, self.wheel_speed_rad_s)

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
        return twins.GyrostatC(self.coefficients, p.wheel_disturbances, p.body_held)

    @property
    def compiled(self) -> bool:
        """True when :meth:`step` runs the C twin (for calls without ``torque_ext_fn``)."""
        return self._c is not None

    @property
    def twin(self) -> GyrostatC | None:
        """The C twin (plant/c ``GyrostatC``) that steps this gyrostat, or None: the tick engine shares
        its state block (tools/composition/mission_engine.py)."""
        return self._c

    # --------------------------------------------------------------- derived quantities
    def wheel_axial_momentum_nms(self) -> Vec3:
        """Rotors' absolute axial momenta ``h_i = Iw_i (Omega_i + a_i . w)``, N m s."""
        w = self.w_bi_sbc
        k = self.coefficients
        return tuple(iw * (om + a[0] * w[0] + a[1] * w[1] + a[2] * w[2])  # type: ignore[return-value]
                     for iw, om, a in zip(k.iw, self.wheel_speed_rad_s, k.axes))

    def wheel_momentum_sbc(self) -> Vec3:
        """Wheels' momentum relative to the body, ``A Iw Omega``, body frame, N m s."""
        k = self.coefficients
        h = [iw * om for iw, om in zip(k.iw, self.wheel_speed_rad_s)]
        return mat_t_vec(k.axes, h)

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
        jw = mat_vec(self.coefficients.jeff, w)
        t = 0.5 * (w[0] * jw[0] + w[1] * jw[1] + w[2] * jw[2])
        return t + sum(0.5 * h * h / iw for h, iw in zip(self.wheel_axial_momentum_nms(), self.coefficients.iw))

    def dcm_bi(self) -> Mat3:
        """Inertial-to-body direction cosine matrix of the current attitude."""
        return quat_to_dcm(self.q_bi)

    def wheel_angle_at(self, i: int, t_s: float) -> float:
        """Rotor ``i``'s angle relative to the body at ``t_s`` inside the last step, rad in [0, 2 pi):
        the cubic Hermite through the step's ends (:class:`plant.rotor_segment.RotorSegment`), times
        outside the step clamped to it."""
        return self.segment.angle_at(i, t_s, self.wheel_angle_rad)

    def substeps_for(self, dt_s: float, motor_torque_nm: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        """Number of RK4 sub-steps a step of ``dt_s`` takes (1 unless resolved forcing is enabled)."""
        p = self.params
        if not p.wheel_disturbances.imbalance_enabled or not p.resolve_wheel_forcing or p.body_held:
            return 1
        return resolved_substeps(p.wheel_disturbances, p.max_wheel_angle_per_substep_rad, self.coefficients.iw,
                                 self.wheel_speed_rad_s, motor_torque_nm, dt_s)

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
        p, k = self.params, self.coefficients
        th0, om0, t0 = list(self.wheel_angle_rad), list(self.wheel_speed_rad_s), self.t_s
        n = self.substeps_for(h, motor_torque_nm)
        self.substeps_last = n
        if p.body_held:
            step_body_held(self, k, motor_torque_nm, h)
        elif not p.wheel_disturbances.imbalance_enabled:
            step_free(self, k, motor_torque_nm, torque_ext_sbc_nm, h, torque_ext_fn)
        elif not p.resolve_wheel_forcing:
            tau_m, tau_e = step_mean_forcing(p.wheel_disturbances, k, self.wheel_speed_rad_s, self.wheel_angle_rad,
                                             motor_torque_nm, torque_ext_sbc_nm, h)
            step_free(self, k, tau_m, tau_e, h, torque_ext_fn)
        else:
            hs = h / n
            for _ in range(n):
                step_forced(self, k, p.wheel_disturbances, motor_torque_nm, torque_ext_sbc_nm, hs, torque_ext_fn)
        self.segment.record(t0, h, th0, om0, self.wheel_angle_rad, self.wheel_speed_rad_s)

    def run(self, duration_s: float, motor_torque_nm: Sequence[float] = (0.0, 0.0, 0.0),
            torque_ext_sbc_nm: Sequence[float] = (0.0, 0.0, 0.0),
            dt_s: float | None = None, torque_ext_fn: TorqueFn | None = None) -> None:
        """Repeated :meth:`step` with constant inputs over ``duration_s`` (a whole number of steps)."""
        h = self.params.step_s if dt_s is None else float(dt_s)
        for _ in range(round(duration_s / h)):
            self.step(motor_torque_nm, torque_ext_sbc_nm, h, torque_ext_fn)


__all__ = [
    "INERTIA_SBC_KGM2", "WHEEL_INERTIA_KGM2", "WHEEL_AXES_SBC", "WHEEL_POSITIONS_SBC_M",
    "DEFAULT_STEP_S", "MAX_WHEEL_ANGLE_PER_SUBSTEP_RAD", "wheel_positions_sbc_m",
    "GyrostatParameters", "Gyrostat",
]
