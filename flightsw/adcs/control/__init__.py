"""ADCS control laws: pure algorithms, no bus, no plant.

Modules
    ``bdot``              B-dot detumbling (Stickler & Alfriend 1976; gain of Avanzini & Giulietti 2012)
                          and the ESL Y-Thomson spin variant.
    ``momentum_dump``     cross-product magnetic momentum dumping, m = K (h_err x B) / |B|^2.
    ``attitude_control``  quaternion feedback wheel control (Wie, Weiss & Arapostathis 1989) with an
                          eigenaxis rate limit, wheel torque and speed limits, wheel speed commands.
    ``reference``         reference attitudes: nadir (ORC), sun tracking, FMC imaging, target tracking.

The magnetic laws return a continuous dipole (A m^2, body frame); its saturation and the 10 ms on-time
grid are ``flightsw.mtq.on_time``'s job, which scales the whole vector so that m x B keeps its direction.

Conventions (shared with ``flightsw.adcs.quaternion`` and the plant): quaternions scalar last,
``q_ba`` is frame b relative to frame a and ``A(q_ba)`` maps a-components to b-components; the product
is Shuster's, ``A(p (x) q) = A(p) A(q)``.  ``q_bi`` is the body (SBC) attitude relative to inertial
(ECI J2000), ``q_ti`` a target attitude, rates ``w_xy_z`` are of frame x relative to y in z axes (rad/s).
SI units throughout; names carry a unit suffix where they could be misread.

Parameters live in frozen dataclasses (one per law) whose defaults are traced to
/work/shared/REFERENCE.md (tagged seed / derived) or marked *assumed*; a bad value raises ValueError
naming the field.  The helpers below are that validation, shared by the modules of this package.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from bus.checks import is_finite_real


def check_finite(name: str, value: float) -> float:
    """``value`` as a float; ValueError naming ``name`` if it is not a finite real number."""
    if not is_finite_real(value):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    return float(value)


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``allow_zero``); ValueError naming ``name`` otherwise."""
    v = check_finite(name, value)
    if v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(f"{name}: expected a {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return v


def check_vector3(name: str, value: Sequence[float]) -> np.ndarray:
    """A finite 3-vector as a float array; ValueError naming ``name`` otherwise."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected three finite numbers, got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected three finite numbers, got {value!r}")
    return v


def check_quaternion(name: str, value: Sequence[float]) -> np.ndarray:
    """A finite, non-zero 4-vector, returned normalised; ValueError naming ``name`` otherwise."""
    try:
        q = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a quaternion [x, y, z, w], got {value!r}") from None
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{name}: expected a finite quaternion [x, y, z, w], got {value!r}")
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise ValueError(f"{name}: quaternion has zero norm")
    return q / n


def check_vector3_f(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    """:func:`check_vector3` without numpy: a finite 3-vector as a tuple of floats."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        v = tuple(map(float, value.tolist() if isinstance(value, np.ndarray) else value))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected three finite numbers, got {value!r}") from None
    if len(v) != 3 or not (math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])):
        raise ValueError(f"{name}: expected three finite numbers, got {value!r}")
    return v


def check_quaternion_f(name: str, value: Sequence[float]) -> tuple[float, float, float, float]:
    """:func:`check_quaternion` without numpy: the normalised quaternion as a tuple of floats."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        q = tuple(map(float, value.tolist() if isinstance(value, np.ndarray) else value))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a quaternion [x, y, z, w], got {value!r}") from None
    if len(q) != 4 or not all(map(math.isfinite, q)):
        raise ValueError(f"{name}: expected a finite quaternion [x, y, z, w], got {value!r}")
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-9:
        raise ValueError(f"{name}: quaternion has zero norm")
    return (x / n, y / n, z / n, w / n)


def check_matrix3(name: str, value: Sequence[Sequence[float]]) -> np.ndarray:
    """A finite 3x3 matrix as a float array; ValueError naming ``name`` otherwise."""
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a finite 3x3 matrix, got {value!r}") from None
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: expected a finite 3x3 matrix, got {value!r}")
    return m
