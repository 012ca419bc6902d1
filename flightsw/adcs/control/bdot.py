"""B-dot detumbling and the ESL Y-Thomson spin variant (magnetometer-only magnetic control laws).

Field rate filter
    The only measurement is the body-frame field ``B`` (T), sampled once per magnetic control period
    ``T`` (1 s) inside the torquers' coil-free window (``flightsw.mtq.on_time.in_clean_window``), so
    successive samples are a period apart and free of the coils' own field.  Its body-frame derivative
    is a first-order filtered backward difference -- the discrete form of ``s / (tau s + 1)``::

        d[k] = (B[k] - B[k-1]) / T                 raw difference (T/s)
        y[k] = a y[k-1] + (1 - a) d[k],  a = exp(-T / tau)

    ``tau = 0`` gives the raw difference; the first difference initialises ``y`` (no start-up
    transient).  Phase lag ``atan(w tau)``: 10 deg at a 2 deg/s tumble with tau = 5 s; noise: the
    0.5 uT magnetometer noise gives a raw difference of 0.7 uT/s rms per axis, the filter cuts it by
    ``sqrt((1 - a) / (1 + a))`` (0.31 at tau = 5 s, ignoring the difference's correlation).

B-dot (Stickler & Alfriend 1976; normalised form and gain of Avanzini & Giulietti 2012)
    Avanzini & Giulietti ("Magnetic detumbling of a rigid spacecraft", JGCD 35(4), 2012) write the law
    with the unit field vector ``b = B / |B|``::

        m = -(k / |B|) db/dt,       db/dt = (dB/dt - (b . dB/dt) b) / |B|
          = -(k / |B|^2) (dB/dt)_perp                        (A m^2)

    Units: k in N m s (= kg m^2 / s), dB/dt in T/s, |B|^2 in T^2: N m s * T/s / T^2 = N m / T = A m^2.
    For a field fixed in inertial space ``dB/dt = -w x B`` (body frame), so the torque is
    ``m x B = -k (w - (w . b) b) = -k w_perp``: the rate component normal to the field is damped at
    ``k / J``, whatever |B|.  The parallel part of plain ``-k dB/dt / |B|^2`` gives no torque and is
    left out (it would only use up the torquers' saturation headroom).
    Gain guide (their Eq. for the "optimal" gain)::

        k = 2 w_o (1 + sin xi_m) J_min

    ``w_o`` orbit rate (rad/s), ``xi_m`` inclination of the orbit to the geomagnetic equator (rad),
    ``J_min`` smallest principal inertia (kg m^2).  Defaults: w_o = 1.108e-3 rad/s [derived],
    xi_m = i = 97.4 deg [seed; the dipole tilt moves it by about +-10 deg, sin varies by < 2 %],
    J_min = Izz = 0.30 kg m^2 [docs/reference.md] -> k = 1.324e-3 N m s.

Y-Thomson spin (ESL, Stellenbosch: Steyn's multi-mode small-satellite ADCS, used on SUNSAT and
SNAP-1 -- Steyn & Hashida 2001; this is our reading of it, the source text was not at hand)
    Detumble into a spin about the body Y axis (the major axis here, Iyy = 0.45 kg m^2, hence a stable
    "Thomson" spin) aligned with the orbit normal::

        m_y = -(k_d / |B|^2) dB_y/dt                           B-dot on Y only: its torque
                                                                m_y (B_z, 0, -B_x) damps w_x, w_z
        w_y_est = (B_x dB_z/dt - B_z dB_x/dt) / (B_x^2 + B_z^2) + w_field_y
        e = w_y_est - w_y_ref
        m_x =  (k_s / |B|) e sgn(B_z)
        m_z = -(k_s / |B|) e sgn(B_x)                           torque about Y:
                                                                -k_s e (|B_x| + |B_z|) / |B|

    The first term of ``w_y_est`` is the turn rate of the field's x-z projection in body axes,
    ``d/dt atan2(B_z, B_x)``, which equals ``w_y - W_y`` when the field turns at ``W`` in inertial
    space and ``w_x = w_z = 0``; ``w_field_y`` adds back ``W_y``: in a near-polar orbit the dipole
    field turns twice per orbit about the orbit normal, ``W_y = -2 w_o`` about body Y = ORC Y
    [derived, assumed as the default].  The ``1/|B|`` normalisation of the spin term (ours) makes its
    torque independent of the field strength, so ``k_s`` is in N m s and ``J_yy / k_s`` is the spin
    time constant.

Saturation and quantisation are ``flightsw.mtq.on_time``'s (the whole vector is scaled).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from flightsw.checks import check_finite, check_positive, check_vector3

#: Orbit rate, docs/reference.md (derived from the seed's mean motion 15.2355 rev/day), rad/s.
ORBIT_RATE_RAD_S = 1.108e-3
#: Orbit inclination, seed (stands in for the geomagnetic-equator inclination xi_m), rad.
ORBIT_INCLINATION_RAD = math.radians(97.4)
#: Smallest principal inertia, docs/reference.md diag(0.40, 0.45, 0.30): Izz, kg m^2.
J_MIN_KGM2 = 0.30
#: Largest principal inertia (the Y-Thomson spin axis), docs/reference.md: Iyy, kg m^2.
J_SPIN_KGM2 = 0.45


def avanzini_gain(orbit_rate_rad_s: float, xi_m_rad: float, j_min_kgm2: float) -> float:
    """``k = 2 w_o (1 + sin xi_m) J_min`` (N m s), Avanzini & Giulietti 2012."""
    w = check_positive("orbit_rate_rad_s", orbit_rate_rad_s)
    xi = check_finite("xi_m_rad", xi_m_rad)
    j = check_positive("j_min_kgm2", j_min_kgm2)
    return 2.0 * w * (1.0 + math.sin(xi)) * j


DEFAULT_GAIN_NMS = avanzini_gain(ORBIT_RATE_RAD_S, ORBIT_INCLINATION_RAD, J_MIN_KGM2)


def _check_common(p) -> None:
    check_positive("period_s", p.period_s)
    check_positive("filter_time_constant_s", p.filter_time_constant_s, allow_zero=True)
    check_positive("min_field_t", p.min_field_t)


@dataclass(frozen=True)
class BdotParams:
    """``gain_nms`` k (N m s) [derived: Avanzini gain for the docs/reference.md orbit and inertia];
    ``filter_time_constant_s`` tau of the rate filter [assumed, 5 s]; ``period_s`` magnetic control
    period [seed, 1 s]; ``min_field_t`` below this |B| the law outputs zero [assumed, 1 uT: the LEO
    field is 20-60 uT, the magnetometer noise 0.5 uT]."""

    gain_nms: float = DEFAULT_GAIN_NMS
    filter_time_constant_s: float = 5.0
    period_s: float = 1.0
    min_field_t: float = 1e-6

    def __post_init__(self) -> None:
        check_positive("gain_nms", self.gain_nms, allow_zero=True)
        _check_common(self)


@dataclass(frozen=True)
class YThomsonParams:
    """``damping_gain_nms`` k_d [derived, the Avanzini gain]; ``spin_gain_nms`` k_s [assumed: the same
    value, a spin time constant Iyy / k_s = 340 s]; ``spin_rate_ref_rad_s`` target body Y rate
    relative to inertial [assumed: -2 w_o, i.e. turning with the field]; ``field_rate_y_rad_s`` the
    field's own turn rate about body Y [derived for a polar orbit: -2 w_o]; filter, period and
    minimum field as in :class:`BdotParams`."""

    damping_gain_nms: float = DEFAULT_GAIN_NMS
    spin_gain_nms: float = DEFAULT_GAIN_NMS
    spin_rate_ref_rad_s: float = -2.0 * ORBIT_RATE_RAD_S
    field_rate_y_rad_s: float = -2.0 * ORBIT_RATE_RAD_S
    filter_time_constant_s: float = 5.0
    period_s: float = 1.0
    min_field_t: float = 1e-6

    def __post_init__(self) -> None:
        check_positive("damping_gain_nms", self.damping_gain_nms, allow_zero=True)
        check_positive("spin_gain_nms", self.spin_gain_nms, allow_zero=True)
        check_finite("spin_rate_ref_rad_s", self.spin_rate_ref_rad_s)
        check_finite("field_rate_y_rad_s", self.field_rate_y_rad_s)
        _check_common(self)


class FieldRateFilter:
    """Filtered backward difference of a 3-vector sampled every ``period_s`` (module docstring)."""

    def __init__(self, period_s: float, time_constant_s: float) -> None:
        self.period_s = check_positive("period_s", period_s)
        tau = check_positive("time_constant_s", time_constant_s, allow_zero=True)
        self.a = math.exp(-self.period_s / tau) if tau > 0.0 else 0.0
        self._last: Optional[np.ndarray] = None
        self._y: Optional[np.ndarray] = None

    def reset(self) -> None:
        """Forget the history (after a gap or an invalid sample)."""
        self._last = None
        self._y = None

    def update(self, x: Sequence[float]) -> Optional[np.ndarray]:
        """Add a sample; the filtered derivative (units of x per second), None until two samples."""
        x = check_vector3("x", x)
        last, self._last = self._last, x
        if last is None:
            return None
        d = (x - last) / self.period_s
        self._y = d if self._y is None else self.a * self._y + (1.0 - self.a) * d
        return self._y.copy()


def bdot_dipole(b_sbc_t: Sequence[float], b_dot_sbc_t_s: Sequence[float], gain_nms: float) -> np.ndarray:
    """``m = -(k / |B|^2) (dB/dt - (b . dB/dt) b)`` (A m^2, body frame); zero for a zero field."""
    b = check_vector3("b_sbc_t", b_sbc_t)
    bd = check_vector3("b_dot_sbc_t_s", b_dot_sbc_t_s)
    k = check_positive("gain_nms", gain_nms, allow_zero=True)
    b2 = float(b @ b)
    if b2 == 0.0:
        return np.zeros(3)
    perp = bd - (float(b @ bd) / b2) * b
    return -(k / b2) * perp


def field_spin_rate_y(b_sbc_t: Sequence[float], b_dot_sbc_t_s: Sequence[float]) -> float:
    """Turn rate of the field's body x-z projection, ``(B_x dB_z - B_z dB_x) / (B_x^2 + B_z^2)``,
    rad/s: the body Y rate relative to the field direction (0 if the projection vanishes)."""
    b = check_vector3("b_sbc_t", b_sbc_t)
    bd = check_vector3("b_dot_sbc_t_s", b_dot_sbc_t_s)
    den = b[0] * b[0] + b[2] * b[2]
    if den == 0.0:
        return 0.0
    return float((b[0] * bd[2] - b[2] * bd[0]) / den)


def y_thomson_dipole(b_sbc_t: Sequence[float], b_dot_sbc_t_s: Sequence[float],
                     params: YThomsonParams = YThomsonParams()) -> tuple[np.ndarray, float]:
    """Y-Thomson dipole (A m^2, body frame) and the Y rate estimate ``w_y_est`` (rad/s)."""
    b = check_vector3("b_sbc_t", b_sbc_t)
    bd = check_vector3("b_dot_sbc_t_s", b_dot_sbc_t_s)
    b2 = float(b @ b)
    w_y = field_spin_rate_y(b, bd) + params.field_rate_y_rad_s
    if b2 == 0.0:
        return np.zeros(3), w_y
    bn = math.sqrt(b2)
    e = w_y - params.spin_rate_ref_rad_s
    ks = params.spin_gain_nms / bn
    m = np.array([ks * e * np.sign(b[2]),
                  -(params.damping_gain_nms / b2) * bd[1],
                  -ks * e * np.sign(b[0])])
    return m, w_y


@dataclass(frozen=True)
class MagneticOutput:
    """A magnetic law's output for one period: ``dipole_sbc_am2`` (zero when not ``valid``),
    ``valid`` (False until the filter has two samples, or with a missing or too weak field),
    ``b_dot_sbc_t_s`` the filtered field rate (None before two samples), ``spin_rate_y_rad_s``
    the Y-Thomson rate estimate (None for plain B-dot)."""

    dipole_sbc_am2: np.ndarray
    valid: bool
    b_dot_sbc_t_s: Optional[np.ndarray] = None
    spin_rate_y_rad_s: Optional[float] = None


class _MagneticLaw:
    def __init__(self, params) -> None:
        self.params = params
        self.filter = FieldRateFilter(params.period_s, params.filter_time_constant_s)

    def reset(self) -> None:
        self.filter.reset()

    def _rate(self, b_sbc_t: Optional[Sequence[float]]):
        """Filtered rate, or None (and a filter reset) for a missing / invalid / too weak sample."""
        if b_sbc_t is None:
            self.filter.reset()
            return None, None
        try:
            b = check_vector3("b_sbc_t", b_sbc_t)
        except ValueError:
            self.filter.reset()
            return None, None
        if float(np.linalg.norm(b)) < self.params.min_field_t:
            self.filter.reset()
            return b, None
        return b, self.filter.update(b)

    def update(self, b_sbc_t: Optional[Sequence[float]]) -> MagneticOutput:
        """The law's command from one field sample, T (body): zero and invalid without a rate."""
        b, rate = self._rate(b_sbc_t)
        if rate is None:
            return MagneticOutput(np.zeros(3), False)
        return self._command(b, rate)

    def _command(self, b: np.ndarray, rate: np.ndarray) -> MagneticOutput:
        raise NotImplementedError


class BdotController(_MagneticLaw):
    """B-dot detumbling, one :meth:`update` per magnetic control period with a clean field sample.

    A missing sample (None), a non-finite one, or |B| below ``min_field_t`` resets the filter and gives
    a zero, invalid command (the filter restarts from the next two good samples).
    """

    params: BdotParams

    def __init__(self, params: BdotParams = BdotParams()) -> None:
        super().__init__(params)

    def _command(self, b: np.ndarray, rate: np.ndarray) -> MagneticOutput:
        return MagneticOutput(bdot_dipole(b, rate, self.params.gain_nms), True, rate)


class YThomsonController(_MagneticLaw):
    """Y-Thomson spin detumbling; same sample handling as :class:`BdotController`."""

    params: YThomsonParams

    def __init__(self, params: YThomsonParams = YThomsonParams()) -> None:
        super().__init__(params)

    def _command(self, b: np.ndarray, rate: np.ndarray) -> MagneticOutput:
        m, w_y = y_thomson_dipole(b, rate, self.params)
        return MagneticOutput(m, True, rate, w_y)
