"""Reaction-wheel disturbance models: imbalance, torque ripple, speed resolution.

The four sources of the thesis' jitter analysis (seed excerpt, Sec. 3.7; values in
docs/reference.md), each switchable in :class:`WheelDisturbanceConfig`:

static imbalance (Us, kg m)
    The rotor's centre of mass sits off the spin axis, so the bearings carry a force of
    magnitude ``Us * Omega^2`` that rotates with the wheel angle ``theta`` in the wheel's
    transverse plane::

        F_sbc = Us * Omega^2 * (cos(theta) u + sin(theta) v)
        tau_sbc = r_w x F_sbc

    with ``(u, v, a)`` a right-handed triad (``a`` the spin axis) and ``r_w`` the wheel's
    position from the spacecraft centre of mass (body frame).  With the wheel axis offset
    ``Dw`` from a parallel body axis (``r_w = Dw u``) the torque is along the spin axis,
    amplitude ``Dw Us Omega^2`` (thesis Eq. 3.7.2).
dynamic imbalance (Ud, kg m^2)
    A rotor product of inertia: a torque of magnitude ``Ud * Omega^2`` rotating in the plane
    normal to the spin axis, ``tau_sbc = Ud Omega^2 (cos(theta+phi) u + sin(theta+phi) v)``
    (thesis Eq. 3.7.4).  It acts on the two body axes transverse to that wheel.
torque ripple
    Motor commutation ripple, ``tau_ripple = k Nmax sin(p theta + phi)`` about the spin axis,
    with ``k = 0.25``, ``Nmax = 5 mNm``, ``p = 6`` (thesis Eq. 3.7.6: the forcing frequency is
    p times the wheel speed).  It is a motor torque, internal to the spacecraft: it acts on
    the rotor and, with opposite sign, on the body (``-a tau_ripple``).  The thesis' amplitude
    ``k Nmax`` is the worst case (the motor at full torque); with ``ripple_scales_with_torque``
    the amplitude is ``k |tau_motor|`` instead: commutation ripple is a fraction of the torque
    the motor produces (its current), so an idle wheel does not cog.
speed resolution (0.5 rpm)
    The wheel speed is commanded in steps of ``dOmega``; each step moves momentum
    ``Iw dOmega`` between rotor and body, so the body rate steps by ``Iw dOmega / I``
    (thesis Eq. 3.7.7).  Modelled by quantising the speed command; the body sees the
    momentum step ``-a Iw dOmega``.

The imbalance terms follow the "simple jitter" description of Basilisk's reaction-wheel
module documentation (Alcorn, Allard and Schaub, "Fully coupled reaction wheel static and
dynamic imbalance for spacecraft jitter modeling", JGCD 2018): imbalance forcing is applied
to the body as an external force and torque, valid while the forcing is small; Wie, "Space
Vehicle Dynamics and Control" (reaction wheel disturbances) gives the same amplitudes.
Consequence: with imbalance enabled, total angular momentum is not conserved (the model omits
the centre-of-mass shift of the rotor that would balance it).  Translation is not modelled: the
static-imbalance force is available for a caller that wants it, the dynamics use its torque.

All vectors are body-frame (SBC) tuples of floats; SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

Vec3 = tuple[float, float, float]

# RW-0.06 class rotor inertia Iw, thesis Sec. 3.7.1 (seed): the one place this number is written;
# the scenario's [wheel] rotor_inertia_kg_m2 defaults to it and carries it to the dynamics.
ROTOR_INERTIA_KG_M2: float = 88.1e-6
# RW-0.06 class wheel, thesis Sec. 3.7.1 (seed): Us = 0.0208 g cm, Ud = 0.0208 g cm^2.
STATIC_IMBALANCE_KGM: float = 0.0208e-3 * 1e-2          # 2.08e-7 kg m
DYNAMIC_IMBALANCE_KGM2: float = 0.0208e-3 * 1e-4        # 2.08e-9 kg m^2
# Maximum wheel torque, docs/reference.md (derived: makes the ripple term 0.34 arcsec/s).
MAX_WHEEL_TORQUE_NM: float = 5e-3
# Thesis Sec. 3.7.2 (seed): ripple 25 % of the maximum torque, p = 6 poles.
RIPPLE_FRACTION: float = 0.25
MOTOR_POLES: int = 6
# Thesis Sec. 3.7.3 (seed): speed resolution 0.5 rpm.
SPEED_RESOLUTION_RPM: float = 0.5
RPM_TO_RAD_S: float = 2.0 * math.pi / 60.0
# Thesis Sec. 3.7.1 (seed): Dw, lever arm of the wheel axis from the body axis, at most 0.1 m.
WHEEL_LEVER_ARM_M: float = 0.1


def transverse_basis(axis_sbc: Sequence[float]) -> tuple[Vec3, Vec3]:
    """Right-handed transverse unit vectors ``(u, v)`` of a spin axis ``a``: ``u x v = a``.

    ``u`` is the cyclic successor of the body axis most aligned with ``a`` (X->Y, Y->Z,
    Z->X), made orthogonal to ``a``; ``v = a x u``.  The wheel angle ``theta`` is measured
    from ``u`` towards ``v`` (positive about ``a``).  For the wheels along X, Y, Z this gives
    ``u`` = Y, Z, X.
    """
    ax, ay, az = _unit(axis_sbc)
    k = max(range(3), key=lambda i: abs((ax, ay, az)[i]))
    e = [0.0, 0.0, 0.0]
    e[(k + 1) % 3] = 1.0
    d = e[0] * ax + e[1] * ay + e[2] * az
    u = _unit((e[0] - d * ax, e[1] - d * ay, e[2] - d * az))
    v = (ay * u[2] - az * u[1], az * u[0] - ax * u[2], ax * u[1] - ay * u[0])
    return u, v


def static_imbalance_force_sbc(us_kgm: float, speed_rad_s: float, angle_rad: float,
                               u_sbc: Vec3, v_sbc: Vec3) -> Vec3:
    """Static-imbalance force on the body, N: ``Us Omega^2 (cos theta u + sin theta v)``."""
    f = us_kgm * speed_rad_s * speed_rad_s
    c = f * math.cos(angle_rad)
    s = f * math.sin(angle_rad)
    return (c * u_sbc[0] + s * v_sbc[0], c * u_sbc[1] + s * v_sbc[1], c * u_sbc[2] + s * v_sbc[2])


def static_imbalance_torque_sbc(us_kgm: float, speed_rad_s: float, angle_rad: float,
                                u_sbc: Vec3, v_sbc: Vec3, position_sbc_m: Vec3) -> Vec3:
    """Static-imbalance torque about the centre of mass, N m: ``r_w x F_sbc``."""
    fx, fy, fz = static_imbalance_force_sbc(us_kgm, speed_rad_s, angle_rad, u_sbc, v_sbc)
    rx, ry, rz = position_sbc_m
    return (ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)


def dynamic_imbalance_torque_sbc(ud_kgm2: float, speed_rad_s: float, angle_rad: float,
                                 u_sbc: Vec3, v_sbc: Vec3, phase_rad: float = 0.0) -> Vec3:
    """Dynamic-imbalance torque, N m: ``Ud Omega^2 (cos(theta+phi) u + sin(theta+phi) v)``."""
    m = ud_kgm2 * speed_rad_s * speed_rad_s
    c = m * math.cos(angle_rad + phase_rad)
    s = m * math.sin(angle_rad + phase_rad)
    return (c * u_sbc[0] + s * v_sbc[0], c * u_sbc[1] + s * v_sbc[1], c * u_sbc[2] + s * v_sbc[2])


def ripple_torque_nm(angle_rad: float, max_torque_nm: float = MAX_WHEEL_TORQUE_NM,
                     fraction: float = RIPPLE_FRACTION, poles: int = MOTOR_POLES,
                     phase_rad: float = 0.0) -> float:
    """Commutation ripple on the rotor about its spin axis, N m: ``k Nmax sin(p theta + phi)``.

    Positive accelerates the rotor; the body receives the reaction ``-a * tau``.
    """
    return fraction * max_torque_nm * math.sin(poles * angle_rad + phase_rad)


def ripple_torque_sbc(axis_sbc: Vec3, angle_rad: float, max_torque_nm: float = MAX_WHEEL_TORQUE_NM,
                      fraction: float = RIPPLE_FRACTION, poles: int = MOTOR_POLES,
                      phase_rad: float = 0.0) -> Vec3:
    """Body-frame reaction of the ripple torque, N m: ``-a k Nmax sin(p theta + phi)``."""
    t = ripple_torque_nm(angle_rad, max_torque_nm, fraction, poles, phase_rad)
    return (-t * axis_sbc[0], -t * axis_sbc[1], -t * axis_sbc[2])


def rotating_mean_factor(phase_advance_rad: float) -> float:
    """Step mean of a forcing that rotates with a phase, over a linear phase advance ``D``, N m/N m.

    ``1/h int_0^h (cos, sin)(phi0 + D t/h) dt = sinc(D/2) (cos, sin)(phi0 + D/2)``, with
    ``sinc(x) = sin(x)/x``: the mean is the mid-step value scaled by ``sinc(D/2)``.  A step
    that holds this mean torque gives the body the forcing's exact impulse over the step.
    """
    x = 0.5 * phase_advance_rad
    if abs(x) < 1e-6:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


def quantise_speed_rad_s(speed_cmd_rad_s: float,
                         resolution_rad_s: float = SPEED_RESOLUTION_RPM * RPM_TO_RAD_S) -> float:
    """Speed command rounded to the nearest multiple of the resolution (0.5 rpm), rad/s."""
    if resolution_rad_s <= 0.0:
        return speed_cmd_rad_s
    return resolution_rad_s * round(speed_cmd_rad_s / resolution_rad_s)


def speed_step_momentum_sbc(axis_sbc: Vec3, wheel_inertia_kgm2: float,
                            speed_step_rad_s: float) -> Vec3:
    """Body angular-momentum change for a wheel speed step, N m s: ``-a Iw dOmega``.

    The momentum moves from body to rotor; the body rate steps by ``J^-1`` of this.
    """
    h = wheel_inertia_kgm2 * speed_step_rad_s
    return (-h * axis_sbc[0], -h * axis_sbc[1], -h * axis_sbc[2])


@dataclass(frozen=True)
class WheelDisturbanceConfig:
    """Switches and parameters of the wheel disturbance sources (thesis defaults, all off).

    The same wheel type (RW-0.06) is assumed for all wheels.  Phases are per wheel, rad.
    ``speed_resolution_enabled`` is honoured by whoever commands wheel speed, through
    :meth:`quantise_speed_command`; the dynamics themselves take the resulting torques.
    """

    static_imbalance_enabled: bool = False
    dynamic_imbalance_enabled: bool = False
    torque_ripple_enabled: bool = False
    speed_resolution_enabled: bool = False
    ripple_scales_with_torque: bool = False
    static_imbalance_kgm: float = STATIC_IMBALANCE_KGM
    dynamic_imbalance_kgm2: float = DYNAMIC_IMBALANCE_KGM2
    max_torque_nm: float = MAX_WHEEL_TORQUE_NM
    ripple_fraction: float = RIPPLE_FRACTION
    motor_poles: int = MOTOR_POLES
    speed_resolution_rpm: float = SPEED_RESOLUTION_RPM
    dynamic_phase_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ripple_phase_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lever_arm_m: float = WHEEL_LEVER_ARM_M     # Dw, each wheel axis from the parallel body axis
    # static-imbalance phase is the wheel angle itself (theta measured from the heavy side)

    def __post_init__(self) -> None:
        for name in ("static_imbalance_kgm", "dynamic_imbalance_kgm2", "max_torque_nm",
                     "ripple_fraction", "speed_resolution_rpm", "lever_arm_m"):
            _check_nonneg(name, getattr(self, name))
        if not isinstance(self.motor_poles, int) or isinstance(self.motor_poles, bool) \
                or self.motor_poles < 1:
            raise ValueError(f"motor_poles must be a positive integer, got {self.motor_poles!r}")
        for name in ("dynamic_phase_rad", "ripple_phase_rad"):
            vals = getattr(self, name)
            if len(vals) != 3 or not all(math.isfinite(float(x)) for x in vals):
                raise ValueError(f"{name} must be three finite numbers, got {vals!r}")

    @property
    def imbalance_enabled(self) -> bool:
        """True when a source that needs sub-stepping (imbalance or ripple) is on."""
        return self.static_imbalance_enabled or self.dynamic_imbalance_enabled \
            or self.torque_ripple_enabled

    def ripple_amplitude_nm(self, motor_torque_nm: float) -> float:
        """Ripple amplitude, N m: ``k Nmax`` (thesis, worst case) or ``k |tau_motor|``."""
        if self.ripple_scales_with_torque:
            return self.ripple_fraction * abs(motor_torque_nm)
        return self.ripple_fraction * self.max_torque_nm

    @property
    def speed_resolution_rad_s(self) -> float:
        """Speed command resolution, rad/s."""
        return self.speed_resolution_rpm * RPM_TO_RAD_S

    def quantise_speed_command(self, speed_cmd_rad_s: float) -> float:
        """The speed command as the wheel electronics realise it (unchanged when disabled)."""
        if not self.speed_resolution_enabled:
            return speed_cmd_rad_s
        return quantise_speed_rad_s(speed_cmd_rad_s, self.speed_resolution_rad_s)


def _check_nonneg(name: str, value: float) -> None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


def _unit(v: Sequence[float]) -> Vec3:
    x, y, z = (float(c) for c in v)
    n = math.sqrt(x * x + y * y + z * z)
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"axis must be a finite non-zero vector, got {tuple(v)!r}")
    return (x / n, y / n, z / n)


__all__ = [
    "ROTOR_INERTIA_KG_M2", "rotating_mean_factor", "STATIC_IMBALANCE_KGM", "DYNAMIC_IMBALANCE_KGM2", "MAX_WHEEL_TORQUE_NM", "RIPPLE_FRACTION",
    "MOTOR_POLES", "SPEED_RESOLUTION_RPM", "RPM_TO_RAD_S", "WHEEL_LEVER_ARM_M",
    "transverse_basis", "static_imbalance_force_sbc", "static_imbalance_torque_sbc",
    "dynamic_imbalance_torque_sbc", "ripple_torque_nm", "ripple_torque_sbc",
    "quantise_speed_rad_s", "speed_step_momentum_sbc", "WheelDisturbanceConfig",
]
