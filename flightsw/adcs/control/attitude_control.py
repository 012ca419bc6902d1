"""Quaternion feedback reaction-wheel control with an eigenaxis slew-rate limit and wheel commands.

Errors (conventions of ``flightsw.adcs.quaternion``)::

    q_e = q_bt = q_bi (x) q_ti^-1, sign chosen with q_e,w >= 0   (body relative to target: shortest way)
    e   = q_e[0:3]                                                (= axis sin(phi/2))
    w_t = A(q_bt) w_ti_t                                          (target rate in body axes)
    w_e = w_bi - w_t                                              (body rate relative to the target)

Law (Wie, Weiss & Arapostathis, "Quaternion feedback regulator for spacecraft eigenaxis rotations",
JGCD 12(3), 1989; Wie, "Space Vehicle Dynamics and Control", 2008, Sec. 7.3), written as a rate loop
around a limited rate command, which is the same law whenever the limit is not active::

    w_c = -(Kp / Kd) e,  then |w_c| <= w_max (scaled, direction kept)
    N   = -Kd J (w_e - w_c) + w x (J w + h_w) + J (A(q_bt) dw_ti_t/dt - w_e x w_t)
        =  -Kp J e - Kd J w_e + ...                  when |w_c| <= w_max

``N`` is the control torque on the body (body frame), ``h_w`` the wheels' momentum relative to the
body (body frame, from the wheel speeds), ``J`` the whole spacecraft's inertia.  The last bracket is
the tracking feed-forward: with it the closed loop is ``J dw_e/dt = -Kp J e - Kd J w_e`` exactly
(``dw_t/dt`` in body axes is ``A dw_ti_t/dt - w_e x w_t``).  For small errors ``e = phi / 2`` and
``de/dt = w_e / 2``, so each axis obeys ``phi'' + Kd phi' + (Kp / 2) phi = 0``::

    Kp = 2 wn^2,   Kd = 2 zeta wn          (docs/reference.md)

Slew-rate limit (after Wie, Bailey & Heiberg, "Rapid multitarget acquisition and pointing control of
agile spacecraft", JGCD 25(1), 2002, who saturate the proportional term so that the rate, not the
torque, is limited).  Far from the target ``|w_c|`` is held at ``w_max`` along ``-e``, i.e. along the
eigenaxis, and the inner loop ``J dw_e/dt = -Kd J (w_e - w_c)`` makes ``w_e`` approach it
exponentially (time constant 1/Kd) without overshoot: the slew is an eigenaxis rotation at
``w_max`` = 2 deg/s [assumed agility, docs/reference.md].  The linear region starts at
``|e| = (Kd / Kp) w_max``, i.e. at ``phi = 2 (zeta / wn) w_max`` (21.3 deg at the defaults).

Torque limit: the wheel torques are ``tau = -(W^T)^-1 N`` (W: wheel spin axes as rows, body frame;
the wheels absorb ``-N``).  If any ``|tau_i|`` exceeds ``tau_max`` = 5 mNm [derived, docs/reference.md]
the whole vector (and N) is scaled down by one factor, which keeps the torque direction (the
eigenaxis) instead of turning it as per-axis clipping would.

Wheel speed command (ESL practice, docs/reference.md): a speed-mode wheel is told the speed it should reach
one control period ``T`` later under that torque::

    Omega_ref[k+1] = Omega[k] + tau T / Iw                    (rad/s, then rpm = rad/s * 60 / 2 pi)

clipped to +-6000 rpm (the encoder's aliasing limit, docs/reference.md), each clip flagged (the wheel then
delivers less torque than asked; the FDIR and momentum management must know).

Default gains [assumed, designed here]: wn = 0.15 rad/s, zeta = 0.8 at T = 1 s gives Kp = 0.045 1/s^2,
Kd = 0.24 1/s, a 2 % settling time 4 / (zeta wn) = 33 s, wn T = 0.15 (the 1 Hz sampling costs little
phase); at the start of a rate-limited slew the torque is Kd Iyy w_max = 3.8 mNm, inside the 5 mNm
limit.  :meth:`AttitudeControlParams.fine_pointing_10hz` gives the 10 Hz option (wn = 0.3 rad/s,
zeta = 0.8: settling 17 s, wn T = 0.03).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from bus.contract import WHEEL_SPEED_LIMIT_RPM
from flightsw.adcs import quaternion as quat
from flightsw.checks import check_matrix3, check_positive, check_quaternion_f, check_vector3_f

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
#: docs/reference.md inertia, whole spacecraft including the rotors, kg m^2.
INERTIA_SBC_KGM2 = ((0.40, 0.0, 0.0), (0.0, 0.45, 0.0), (0.0, 0.0, 0.30))
#: RW-0.06 rotor inertia, seed, kg m^2.
WHEEL_INERTIA_KGM2 = 88.1e-6
#: Wheel spin axes along body X, Y, Z (rows), as in the plant [seed: three wheels].
WHEEL_AXES_SBC = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class AttitudeControlParams:
    """Quaternion feedback parameters.

    ``natural_frequency_rad_s`` wn, ``damping_ratio`` zeta [assumed, module docstring];
    ``max_slew_rate_rad_s`` w_max [assumed agility: 2 deg/s]; ``max_wheel_torque_nm`` [derived:
    5 mNm]; ``max_wheel_speed_rpm`` [derived: 6000 rpm]; ``period_s`` control period T [seed: 1 s
    ADCS rate group; 0.1 s for the fine-pointing option]; ``inertia_sbc_kgm2`` J [docs/reference.md];
    ``wheel_inertia_kgm2`` Iw [seed]; ``wheel_axes_sbc`` spin axes (rows) [seed: along X, Y, Z].
    """

    natural_frequency_rad_s: float = 0.15
    damping_ratio: float = 0.8
    max_slew_rate_rad_s: float = math.radians(2.0)
    max_wheel_torque_nm: float = 5e-3
    max_wheel_speed_rpm: float = float(WHEEL_SPEED_LIMIT_RPM)
    period_s: float = 1.0
    inertia_sbc_kgm2: tuple = INERTIA_SBC_KGM2
    wheel_inertia_kgm2: float = WHEEL_INERTIA_KGM2
    wheel_axes_sbc: tuple = WHEEL_AXES_SBC

    def __post_init__(self) -> None:
        for name in ("natural_frequency_rad_s", "damping_ratio", "max_slew_rate_rad_s",
                     "max_wheel_torque_nm", "max_wheel_speed_rpm", "period_s", "wheel_inertia_kgm2"):
            check_positive(name, getattr(self, name))
        j = check_matrix3("inertia_sbc_kgm2", self.inertia_sbc_kgm2)
        if not np.allclose(j, j.T, rtol=0.0, atol=1e-12) or np.any(np.linalg.eigvalsh(j) <= 0.0):
            raise ValueError(f"inertia_sbc_kgm2: expected a symmetric positive definite matrix, got {j!r}")
        w = check_matrix3("wheel_axes_sbc", self.wheel_axes_sbc)
        if not np.allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-9) or abs(np.linalg.det(w)) < 1e-6:
            raise ValueError(f"wheel_axes_sbc: expected three independent unit vectors, got {w!r}")
        if self.natural_frequency_rad_s * self.period_s > 0.5:
            raise ValueError(f"natural_frequency_rad_s: wn T = {self.natural_frequency_rad_s * self.period_s:.3g} "
                             "> 0.5, too fast for the sampled loop")

    @property
    def kp(self) -> float:
        """``Kp = 2 wn^2`` (1/s^2)."""
        return 2.0 * self.natural_frequency_rad_s ** 2

    @property
    def kd(self) -> float:
        """``Kd = 2 zeta wn`` (1/s)."""
        return 2.0 * self.damping_ratio * self.natural_frequency_rad_s

    @classmethod
    def fine_pointing_10hz(cls, **overrides) -> "AttitudeControlParams":
        """The 10 Hz fine-pointing option: T = 0.1 s, wn = 0.3 rad/s, zeta = 0.8 [assumed]."""
        base = cls(natural_frequency_rad_s=0.3, damping_ratio=0.8, period_s=0.1)
        return replace(base, **overrides) if overrides else base


@dataclass(frozen=True)
class AttitudeCommand:
    """One control step's output.

    ``body_torque_nm`` N applied to the body after the torque limit (body frame);
    ``wheel_torque_nm`` motor torque per wheel (= -N resolved on the wheel axes);
    ``wheel_speed_ref_rpm`` speed command per wheel (None when no wheel speeds were given);
    ``error_angle_rad`` |phi| of q_e; ``rate_limited`` the slew-rate limit is active;
    ``torque_saturated`` the torque vector was scaled down; ``torque_scale`` that factor;
    ``speed_saturated`` per wheel, the speed command was clipped.
    """

    body_torque_nm: np.ndarray
    wheel_torque_nm: np.ndarray
    wheel_speed_ref_rpm: Optional[np.ndarray]
    error_angle_rad: float
    rate_limited: bool
    torque_saturated: bool
    torque_scale: float
    speed_saturated: tuple[bool, bool, bool]


# The control step works on plain floats (flightsw/adcs/quaternion.py: numpy's per-call cost
# dominates at 3 elements); the public functions return arrays.  The operations are numpy's, in
# its order, so the same bits: the DCM products stay numpy's (``quat.mat_vec_blas``: OpenBLAS
# rounds them with fused multiply-adds); J's are row sums, the same bits for the flight's diagonal
# J (one product per row), within an ulp for another.

def _wheel_momentum(om: Sequence[float], params: AttitudeControlParams) -> tuple[float, float, float]:
    iw = params.wheel_inertia_kgm2
    return quat.mat_t_vec_f(_flat(params.wheel_axes_sbc), (iw * om[0], iw * om[1], iw * om[2]))


def wheel_momentum_sbc(wheel_speed_rad_s: Sequence[float],
                       params: AttitudeControlParams = AttitudeControlParams()) -> np.ndarray:
    """``h_w = W^T Iw Omega``: the wheels' momentum relative to the body, body frame (N m s)."""
    return np.array(_wheel_momentum(check_vector3_f("wheel_speed_rad_s", wheel_speed_rad_s), params))


def _flat(m) -> tuple[float, ...]:
    """A 3x3 nested tuple (the params' form) flat row-major."""
    (a, b, c), (d, e, f), (g, h, i) = m
    return (float(a), float(b), float(c), float(d), float(e), float(f), float(g), float(h), float(i))


def _control_torque(q_bi, w, q_ti, wt_t, hw, params: AttitudeControlParams,
                    dwt_t) -> tuple[tuple[float, float, float], bool, float]:
    q_e = quat.error_f(check_quaternion_f("q_ti", q_ti), check_quaternion_f("q_bi", q_bi))
    a_bt = quat.to_dcm_f(q_e)
    w_t = quat.mat_vec_blas(a_bt, wt_t)
    w_e = (w[0] - w_t[0], w[1] - w_t[1], w[2] - w_t[2])
    k = -(params.kp / params.kd)
    w_c = (k * q_e[0], k * q_e[1], k * q_e[2])
    n_c = quat.norm_f(w_c)
    w_max = params.max_slew_rate_rad_s
    limited = n_c > w_max
    if limited:
        f = w_max / n_c
        w_c = (w_c[0] * f, w_c[1] * f, w_c[2] * f)
    j = _flat(params.inertia_sbc_kgm2)
    kd = -params.kd
    jd = quat.mat_vec_f(j, (w_e[0] - w_c[0], w_e[1] - w_c[1], w_e[2] - w_c[2]))
    jw = quat.mat_vec_f(j, w)
    gyro = quat.cross_f(w, (jw[0] + hw[0], jw[1] + hw[1], jw[2] + hw[2]))
    a_dw = quat.mat_vec_blas(a_bt, dwt_t)
    c = quat.cross_f(w_e, w_t)
    ff = quat.mat_vec_f(j, (a_dw[0] - c[0], a_dw[1] - c[1], a_dw[2] - c[2]))
    n = (kd * jd[0] + gyro[0] + ff[0], kd * jd[1] + gyro[1] + ff[1], kd * jd[2] + gyro[2] + ff[2])
    return n, limited, quat.angle_rad_f(q_e)


def control_torque(q_bi: Sequence[float], w_bi_sbc: Sequence[float], q_ti: Sequence[float],
                   w_ti_t: Sequence[float], h_wheels_sbc_nms: Sequence[float],
                   params: AttitudeControlParams = AttitudeControlParams(),
                   dw_ti_t: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, bool, float]:
    """Unlimited control torque N (N m, body frame), whether the rate limit is active, and |phi|.

    ``w_ti_t`` target rate (rad/s, target axes), ``dw_ti_t`` its derivative (rad/s^2, target axes).
    """
    w = check_vector3_f("w_bi_sbc", w_bi_sbc)
    hw = check_vector3_f("h_wheels_sbc_nms", h_wheels_sbc_nms)
    wt_t = check_vector3_f("w_ti_t", w_ti_t)
    dwt_t = check_vector3_f("dw_ti_t", dw_ti_t)
    n, limited, angle = _control_torque(q_bi, w, q_ti, wt_t, hw, params, dwt_t)
    return np.array(n), limited, angle


_AXES_INVERSE: dict[tuple, Optional[tuple[float, ...]]] = {}


def _axes_inverse(axes) -> Optional[tuple[float, ...]]:
    """(W^T)^-1 flat row-major, None for the identity (then tau = -N exactly, as LAPACK's solve
    gives it); cached per axes."""
    a = _flat(axes)
    if a not in _AXES_INVERSE:
        identity = a == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        _AXES_INVERSE[a] = None if identity else tuple(np.linalg.inv(np.reshape(a, (3, 3)).T).ravel().tolist())
    return _AXES_INVERSE[a]


def _limit_torque(n: Sequence[float], params: AttitudeControlParams) -> tuple[tuple, tuple, float]:
    inv = _axes_inverse(params.wheel_axes_sbc)
    if inv is None:
        tau = (-n[0], -n[1], -n[2])
    else:
        t0, t1, t2 = quat.mat_vec_f(inv, n)
        tau = (-t0, -t1, -t2)
    peak = max(abs(tau[0]), abs(tau[1]), abs(tau[2]))
    scale = params.max_wheel_torque_nm / peak if peak > params.max_wheel_torque_nm else 1.0
    return ((n[0] * scale, n[1] * scale, n[2] * scale), (tau[0] * scale, tau[1] * scale, tau[2] * scale),
            scale)


def limit_torque(body_torque_nm: Sequence[float],
                 params: AttitudeControlParams = AttitudeControlParams()) -> tuple[np.ndarray, np.ndarray, float]:
    """Wheel torques ``tau = -(W^T)^-1 N``, scaled together so that max |tau_i| <= tau_max.

    Returns (limited body torque N, wheel torques tau, scale factor <= 1).
    """
    n, tau, scale = _limit_torque(check_vector3_f("body_torque_nm", body_torque_nm), params)
    return np.array(n), np.array(tau), scale


def _wheel_speed_command(om, tau, params: AttitudeControlParams) -> tuple[tuple, tuple[bool, bool, bool]]:
    t, iw, lim = params.period_s, params.wheel_inertia_kgm2, params.max_wheel_speed_rpm
    ref = [(om[i] + tau[i] * t / iw) * RPM_PER_RAD_S for i in range(3)]
    sat = (abs(ref[0]) > lim, abs(ref[1]) > lim, abs(ref[2]) > lim)
    return tuple(min(max(x, -lim), lim) for x in ref), sat


def wheel_speed_command(wheel_speed_rad_s: Sequence[float], wheel_torque_nm: Sequence[float],
                        params: AttitudeControlParams = AttitudeControlParams()) -> tuple[np.ndarray, tuple[bool, bool, bool]]:
    """``Omega_ref = Omega + tau T / Iw`` in rpm, clipped to +-max_wheel_speed_rpm; per-wheel clip flags."""
    ref, sat = _wheel_speed_command(check_vector3_f("wheel_speed_rad_s", wheel_speed_rad_s),
                                    check_vector3_f("wheel_torque_nm", wheel_torque_nm), params)
    return np.array(ref), sat


class QuaternionFeedback:
    """The attitude controller: one :meth:`update` per control period (``params.period_s``)."""

    def __init__(self, params: AttitudeControlParams = AttitudeControlParams()) -> None:
        self.params = params

    def update(self, q_bi: Sequence[float], w_bi_sbc: Sequence[float], q_ti: Sequence[float],
               w_ti_t: Sequence[float], wheel_speed_rad_s: Optional[Sequence[float]] = None,
               h_wheels_sbc_nms: Optional[Sequence[float]] = None,
               dw_ti_t: Sequence[float] = (0.0, 0.0, 0.0),
               disturbance_nm: Optional[Sequence[float]] = None) -> AttitudeCommand:
        """Torques and wheel speed commands from the estimated state and the reference.

        ``disturbance_nm`` the external torque the flight knows or estimates (body frame, N m): the
        wheels cancel it (``N - T_d``) instead of letting the attitude lag until the PD term balances it.

        The wheel momentum comes from ``wheel_speed_rad_s`` (measured, relative to the body) unless
        ``h_wheels_sbc_nms`` is given; with neither it is taken as zero and no speed command is made.
        """
        p = self.params
        om = None if wheel_speed_rad_s is None else check_vector3_f("wheel_speed_rad_s", wheel_speed_rad_s)
        if h_wheels_sbc_nms is not None:
            hw = check_vector3_f("h_wheels_sbc_nms", h_wheels_sbc_nms)
        elif om is not None:
            hw = _wheel_momentum(om, p)
        else:
            hw = (0.0, 0.0, 0.0)
        n, limited, angle = _control_torque(q_bi, check_vector3_f("w_bi_sbc", w_bi_sbc), q_ti,
                                            check_vector3_f("w_ti_t", w_ti_t), hw, p,
                                            check_vector3_f("dw_ti_t", dw_ti_t))
        if disturbance_nm is not None:
            d = check_vector3_f("disturbance_nm", disturbance_nm)
            n = (n[0] - d[0], n[1] - d[1], n[2] - d[2])
        n_lim, tau, scale = _limit_torque(n, p)
        ref, sat = (None, (False, False, False))
        if om is not None:
            ref, sat = _wheel_speed_command(om, tau, p)
            ref = np.array(ref)
        return AttitudeCommand(body_torque_nm=np.array(n_lim), wheel_torque_nm=np.array(tau), wheel_speed_ref_rpm=ref,
                               error_angle_rad=angle, rate_limited=limited, torque_saturated=scale < 1.0,
                               torque_scale=scale, speed_saturated=sat)
