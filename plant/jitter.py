"""Reaction-wheel jitter budget: the thesis' analytic Z-axis table, and the same terms measured.

Analytic budget (thesis Sec. 3.7, Eqs. 3.7.1-3.7.8; table in docs/reference.md), all about body Z::

    wheel speed               Omega = h_req / Iw                          rad/s
    static imbalance          dw/dt = Dw Us Omega^2 / Izz,  w = (dw/dt) / Omega
    dynamic imbalance         dw/dt = Ud Omega^2 / Izz,     w = (dw/dt) / Omega
    torque ripple             w = k Nmax / (Izz Omega p)     (forcing at p Omega)
    speed resolution          w = dOmega Iw / Izz             (one 0.5 rpm step)
    total                     linear sum of the four rates (worst case)

A sinusoidal acceleration of amplitude ``a`` at frequency ``f`` integrates to a rate of amplitude
``a / f``, which is why each imbalance rate is its acceleration over ``Omega``.  Rates are given in
arcsec/s (1 rad = 180*3600/pi arcsec).  The thesis rounds each printed value separately from the
unrounded chain (5.99 is 0.0121634/418.84, not 0.012/418.8 = 5.91): :data:`THESIS_DIGITS` states
the digits it prints, and :func:`round_like_thesis` applies them.

Measured budget (:func:`measure_jitter`): for each source alone, a free body with the gyrostat of
:mod:`plant.dynamics` (sub-stepped RK4 at the default 0.4 rad of forcing phase per sub-step), one
wheel at the worst-case speed ``h_req/Iw``:

* static: the Z wheel with its axis offset ``Dw`` from body Z (``r_w = Dw X``): torque about Z;
* dynamic: the X wheel: torque rotating in the body Y-Z plane, measured on Y and Z;
* ripple: the Z wheel, forcing at ``p Omega`` about Z;
* speed resolution: the Z wheel's speed command moves by less than one 0.5 rpm step, the quantised
  command realises one whole step as a motor-torque pulse over one 5 ms tick; this term is a step,
  not an oscillation, so what is measured is the size of the body-rate step (mean rate after the
  pulse minus mean rate before), which is what the thesis' ``dOmega Iw / Izz`` describes.

For the oscillating terms the body rate on each axis is fitted by linear least squares to
``s sin(f t) + c cos(f t) + d + e t`` at the known forcing frequency ``f`` (the constant and trend
absorb the start transient); the amplitude is ``sqrt(s^2 + c^2)``.  Expected per-axis values use
that axis' inertia (``Ud Omega / Iyy`` on Y).  Two small, physical differences remain: the body
responds with the inertia it sees with free rotors, ``J - Iw a a^T`` (0.03 % below Izz for the Z
wheel: static, ripple and resolution read 0.03 % high), and for the dynamic imbalance the X wheel's
own momentum ``h = Iw Omega`` couples Y and Z gyroscopically; with a torque rotating at ``Omega``
the response grows by about ``h/Omega (1/Iyy + 1/Izz) = Iw (1/Iyy + 1/Izz)`` = 0.05 %.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from bus.checks import is_finite_real
from bus.contract import TICK_S
from bus.nodes import AXES
from plant.dynamics import Gyrostat, GyrostatParameters
from plant.wheel_disturbances import (
    DYNAMIC_IMBALANCE_KGM2,
    MAX_WHEEL_TORQUE_NM,
    MOTOR_POLES,
    RIPPLE_FRACTION,
    ROTOR_INERTIA_KG_M2,
    RPM_TO_RAD_S,
    SPEED_RESOLUTION_RPM,
    STATIC_IMBALANCE_KGM,
    WHEEL_LEVER_ARM_M,
    WheelDisturbanceConfig,
)

# Arcseconds per radian.
ARCSEC_PER_RAD: float = 180.0 * 3600.0 / math.pi
# Wheel speed-loop / encoder tick used for the speed-step pulse, s (docs/reference.md: encoder every 5 ms).
SPEED_STEP_PULSE_S: float = TICK_S
# Forcing periods simulated per oscillating source, and samples per forcing period [chosen].
FIT_PERIODS: int = 20
SAMPLES_PER_PERIOD: int = 8

#: Keys of the analytic budget, in the thesis' order.
BUDGET_KEYS: tuple[str, ...] = (
    "wheel_speed_rad_s", "static_accel_rad_s2", "static_rate_arcsec_s", "dynamic_accel_rad_s2",
    "dynamic_rate_arcsec_s", "ripple_rate_arcsec_s", "resolution_rate_arcsec_s",
    "total_rate_arcsec_s", "requirement_arcsec_s")

#: How the thesis prints each value: ("decimals", n) or ("significant", n).
THESIS_DIGITS: dict[str, tuple[str, int]] = {
    "wheel_speed_rad_s": ("decimals", 1),       # 418.8
    "static_accel_rad_s2": ("significant", 2),  # 0.012
    "static_rate_arcsec_s": ("decimals", 2),    # 5.99
    "dynamic_accel_rad_s2": ("significant", 2),  # 0.0012
    "dynamic_rate_arcsec_s": ("decimals", 1),   # 0.6 (0.599 unrounded)
    "ripple_rate_arcsec_s": ("decimals", 2),    # 0.34
    "resolution_rate_arcsec_s": ("decimals", 2),  # 3.17
    "total_rate_arcsec_s": ("decimals", 1),     # 10.1
    "requirement_arcsec_s": ("decimals", 1),    # 72.8
}


@dataclass(frozen=True)
class JitterParameters:
    """Inputs of the jitter budget, thesis defaults (seed Sec. 3.7; docs/reference.md).

    Ixx and Iyy are the project's assumed values; only Izz enters the thesis' table.
    """

    required_momentum_nms: float = 36.9e-3      # h_req, worst-case momentum capability
    wheel_inertia_kgm2: float = ROTOR_INERTIA_KG_M2       # Iw, RW-0.06 rotor
    static_imbalance_kgm: float = STATIC_IMBALANCE_KGM    # Us = 0.0208 g cm
    dynamic_imbalance_kgm2: float = DYNAMIC_IMBALANCE_KGM2  # Ud = 0.0208 g cm^2
    lever_arm_m: float = WHEEL_LEVER_ARM_M      # Dw, wheel axis to body Z axis (maximum)
    inertia_xx_kgm2: float = 0.40
    inertia_yy_kgm2: float = 0.45
    inertia_zz_kgm2: float = 0.30               # Izz
    max_torque_nm: float = MAX_WHEEL_TORQUE_NM  # Nmax
    ripple_fraction: float = RIPPLE_FRACTION    # ripple as a fraction of Nmax
    motor_poles: int = MOTOR_POLES              # p
    speed_resolution_rpm: float = SPEED_RESOLUTION_RPM  # dOmega
    requirement_arcsec_s: float = 72.8          # stability requirement

    _POSITIVE = ("required_momentum_nms", "wheel_inertia_kgm2", "inertia_xx_kgm2",
                 "inertia_yy_kgm2", "inertia_zz_kgm2", "requirement_arcsec_s")
    _NONNEGATIVE = ("static_imbalance_kgm", "dynamic_imbalance_kgm2", "lever_arm_m",
                    "max_torque_nm", "ripple_fraction", "speed_resolution_rpm")

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "motor_poles":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ValueError(f"motor_poles must be a positive integer, got {v!r}")
                continue
            if not is_finite_real(v):
                raise ValueError(f"{f.name} must be a finite number, got {v!r}")
            if f.name in self._POSITIVE and v <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {v!r}")
            if f.name in self._NONNEGATIVE and v < 0.0:
                raise ValueError(f"{f.name} must be >= 0, got {v!r}")
        if self.inertia_zz_kgm2 <= self.wheel_inertia_kgm2:
            raise ValueError("inertia_zz_kgm2 must exceed wheel_inertia_kgm2")

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> "JitterParameters":
        """Build from a mapping (e.g. a scenario TOML table); unknown keys raise ValueError."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"unknown jitter parameter(s): {', '.join(unknown)}")
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict."""
        return asdict(self)


def analytic_budget(p: JitterParameters | None = None) -> dict[str, float]:
    """The thesis' Z-axis jitter budget at full precision (keys :data:`BUDGET_KEYS`)."""
    p = p if p is not None else JitterParameters()
    om = p.required_momentum_nms / p.wheel_inertia_kgm2
    izz = p.inertia_zz_kgm2
    static_acc = p.lever_arm_m * p.static_imbalance_kgm * om * om / izz
    dyn_acc = p.dynamic_imbalance_kgm2 * om * om / izz
    static_rate = static_acc / om * ARCSEC_PER_RAD
    dyn_rate = dyn_acc / om * ARCSEC_PER_RAD
    ripple_rate = p.ripple_fraction * p.max_torque_nm / (izz * om * p.motor_poles) * ARCSEC_PER_RAD
    res_rate = p.speed_resolution_rpm * RPM_TO_RAD_S * p.wheel_inertia_kgm2 / izz * ARCSEC_PER_RAD
    return {
        "wheel_speed_rad_s": om,
        "static_accel_rad_s2": static_acc,
        "static_rate_arcsec_s": static_rate,
        "dynamic_accel_rad_s2": dyn_acc,
        "dynamic_rate_arcsec_s": dyn_rate,
        "ripple_rate_arcsec_s": ripple_rate,
        "resolution_rate_arcsec_s": res_rate,
        "total_rate_arcsec_s": static_rate + dyn_rate + ripple_rate + res_rate,
        "requirement_arcsec_s": p.requirement_arcsec_s,
    }


def round_like_thesis(budget: dict[str, float]) -> dict[str, float]:
    """Each value rounded to the digits the thesis prints (:data:`THESIS_DIGITS`)."""
    out = {}
    for k, v in budget.items():
        mode, n = THESIS_DIGITS.get(k, ("significant", 6))
        out[k] = _round(v, n) if mode == "decimals" else _round_sig(v, n)
    return out


def _round(x: float, n: int) -> float:
    return float(round(x, n))


def _round_sig(x: float, n: int) -> float:
    if x == 0.0 or not math.isfinite(x):
        return x
    return float(round(x, n - 1 - math.floor(math.log10(abs(x)))))


# ----------------------------------------------------------------------------- measurement

def fit_amplitude(t_s: np.ndarray, y: np.ndarray, freq_rad_s: float) -> float:
    """Amplitude of the ``freq_rad_s`` component of ``y(t)``: least squares on sin, cos, 1, t."""
    t = np.asarray(t_s, dtype=float)
    m = np.column_stack([np.sin(freq_rad_s * t), np.cos(freq_rad_s * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(m, np.asarray(y, dtype=float), rcond=None)
    return float(math.hypot(coef[0], coef[1]))


_AXES = tuple(a.lower() for a in AXES)      # "x", "y", "z": the keys of the per-axis results


def _gyrostat(p: JitterParameters, cfg: WheelDisturbanceConfig, wheel: int,
              positions: tuple, speed_rad_s: float) -> Gyrostat:
    gp = GyrostatParameters(
        inertia_sbc_kgm2=((p.inertia_xx_kgm2, 0.0, 0.0), (0.0, p.inertia_yy_kgm2, 0.0),
                          (0.0, 0.0, p.inertia_zz_kgm2)),
        wheel_inertia_kgm2=(p.wheel_inertia_kgm2,) * 3,
        wheel_positions_sbc_m=positions,
        wheel_disturbances=cfg)
    speeds = [0.0, 0.0, 0.0]
    speeds[wheel] = speed_rad_s
    return Gyrostat(gp, wheel_speed_rad_s=speeds)


def _oscillation(p: JitterParameters, cfg: WheelDisturbanceConfig, wheel: int, positions: tuple,
                 harmonic: int) -> dict[str, float]:
    """Fitted body-rate amplitude per axis (arcsec/s) at ``harmonic`` x wheel speed."""
    om = p.required_momentum_nms / p.wheel_inertia_kgm2
    g = _gyrostat(p, cfg, wheel, positions, om)
    freq = harmonic * om
    dt = 2.0 * math.pi / freq / SAMPLES_PER_PERIOD
    n = FIT_PERIODS * SAMPLES_PER_PERIOD
    t = np.empty(n)
    w = np.empty((n, 3))
    for k in range(n):
        g.step(dt_s=dt)
        t[k] = g.t_s
        w[k] = g.w_bi_sbc
    return {ax: fit_amplitude(t, w[:, i], freq) * ARCSEC_PER_RAD for i, ax in enumerate(_AXES)}


def _resolution_step(p: JitterParameters) -> dict[str, float]:
    """Body-rate step per axis (arcsec/s) from one quantised speed-command step of the Z wheel."""
    cfg = WheelDisturbanceConfig(speed_resolution_enabled=True,
                                 speed_resolution_rpm=p.speed_resolution_rpm)
    om0 = cfg.quantise_speed_command(p.required_momentum_nms / p.wheel_inertia_kgm2)
    g = _gyrostat(p, cfg, 2, ((0.0, 0.0, 0.0),) * 3, om0)
    # the speed loop asks for a little more than half a step; the electronics realise a whole one
    cmd = cfg.quantise_speed_command(om0 + 0.6 * cfg.speed_resolution_rad_s)
    impulse = p.wheel_inertia_kgm2 * (cmd - om0)
    n_side = 10
    before, after = [], []
    for _ in range(n_side):
        g.step(dt_s=SPEED_STEP_PULSE_S)
        before.append(list(g.w_bi_sbc))
    g.step((0.0, 0.0, impulse / SPEED_STEP_PULSE_S), dt_s=SPEED_STEP_PULSE_S)
    for _ in range(n_side):
        g.step(dt_s=SPEED_STEP_PULSE_S)
        after.append(list(g.w_bi_sbc))
    b = np.mean(before, axis=0)
    a = np.mean(after, axis=0)
    return {ax: abs(float(a[i] - b[i])) * ARCSEC_PER_RAD for i, ax in enumerate(_AXES)}


def expected_by_axis(p: JitterParameters | None = None) -> dict[str, dict[str, float]]:
    """Analytic amplitude per source and affected axis (arcsec/s), each axis with its own inertia."""
    p = p if p is not None else JitterParameters()
    om = p.required_momentum_nms / p.wheel_inertia_kgm2
    izz, iyy = p.inertia_zz_kgm2, p.inertia_yy_kgm2
    r = ARCSEC_PER_RAD
    return {
        "static": {"z": p.lever_arm_m * p.static_imbalance_kgm * om / izz * r},
        "dynamic": {"y": p.dynamic_imbalance_kgm2 * om / iyy * r,
                    "z": p.dynamic_imbalance_kgm2 * om / izz * r},
        "ripple": {"z": p.ripple_fraction * p.max_torque_nm / (izz * om * p.motor_poles) * r},
        "resolution": {"z": p.speed_resolution_rpm * RPM_TO_RAD_S * p.wheel_inertia_kgm2 / izz * r},
    }


def measure_jitter(p: JitterParameters | None = None) -> dict[str, Any]:
    """Simulate each source alone and measure its body-rate jitter (see module docstring).

    Returns, per source ``s`` in static, dynamic, ripple, resolution: ``measured_s_rate_arcsec_s``
    (on Z, comparable with the thesis' value), ``measured_s_axes`` (axes physics says it acts on),
    ``measured_s_rate_by_axis_arcsec_s``, ``measured_s_expected_by_axis_arcsec_s``,
    ``measured_s_rel_error_by_axis`` and ``measured_s_off_axes_max_arcsec_s`` (largest response on
    the other axes); plus ``measured_total_rate_arcsec_s`` (Z, linear sum).
    """
    p = p if p is not None else JitterParameters()
    dw = p.lever_arm_m
    zero3 = ((0.0, 0.0, 0.0),) * 3
    runs = {
        "static": _oscillation(p, WheelDisturbanceConfig(
            static_imbalance_enabled=True, static_imbalance_kgm=p.static_imbalance_kgm),
            2, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (dw, 0.0, 0.0)), 1),
        "dynamic": _oscillation(p, WheelDisturbanceConfig(
            dynamic_imbalance_enabled=True, dynamic_imbalance_kgm2=p.dynamic_imbalance_kgm2),
            0, zero3, 1),
        "ripple": _oscillation(p, WheelDisturbanceConfig(
            torque_ripple_enabled=True, max_torque_nm=p.max_torque_nm,
            ripple_fraction=p.ripple_fraction, motor_poles=p.motor_poles),
            2, zero3, p.motor_poles),
        "resolution": _resolution_step(p),
    }
    expected = expected_by_axis(p)
    out: dict[str, Any] = {}
    total = 0.0
    for src, by_axis in runs.items():
        axes = list(expected[src])
        exp = expected[src]
        out[f"measured_{src}_rate_arcsec_s"] = by_axis["z"]
        out[f"measured_{src}_axes"] = axes
        out[f"measured_{src}_rate_by_axis_arcsec_s"] = {a: by_axis[a] for a in axes}
        out[f"measured_{src}_expected_by_axis_arcsec_s"] = exp
        out[f"measured_{src}_rel_error_by_axis"] = {
            a: (by_axis[a] - exp[a]) / exp[a] if exp[a] else 0.0 for a in axes}
        out[f"measured_{src}_off_axes_max_arcsec_s"] = max(
            (by_axis[a] for a in _AXES if a not in axes), default=0.0)
        total += by_axis["z"]
    out["measured_total_rate_arcsec_s"] = total
    return out


__all__ = [
    "ARCSEC_PER_RAD", "BUDGET_KEYS", "THESIS_DIGITS", "JitterParameters", "analytic_budget",
    "round_like_thesis", "fit_amplitude", "expected_by_axis", "measure_jitter",
]
