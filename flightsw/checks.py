"""The flight software's argument checks, one home: each returns the value checked, in the type the
caller computes with, or raises ValueError naming the argument and saying what was expected.

    check_finite      a finite real number, as a float           (bus/checks.py ``finite``)
    check_positive    > 0, or >= 0 with ``allow_zero``, as a float (bus/checks.py ``finite``)
    check_vector3     three finite numbers, as a float array
    check_quaternion  a finite non-zero 4-vector, normalised
    check_matrix3     a finite 3x3 matrix, as a float array
    check_vector3_f, check_quaternion_f   check_vector3 and check_quaternion without numpy: tuples of floats

The scalar checks are bus/checks.py's (the one finite-number test every side uses); the array
checks are the flight side's own (the plant and the tools check their inputs on their own side).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from bus.checks import finite


def check_finite(name: str, value: float) -> float:
    """``value`` as a float; ValueError naming ``name`` if it is not a finite real number."""
    return finite(name, value)


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``allow_zero``) as a float; ValueError naming ``name`` otherwise."""
    return finite(name, value, 0.0, lo_open=not allow_zero)


def _finite_array(name: str, value, shape: tuple[int, ...], expected: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` with every element finite; ValueError naming ``name`` and
    what was ``expected`` otherwise."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected {expected}, got {value!r}")
    return a


def check_vector3(name: str, value: Sequence[float]) -> np.ndarray:
    """A finite 3-vector as a float array; ValueError naming ``name`` otherwise."""
    return _finite_array(name, value, (3,), "three finite numbers")


def check_quaternion(name: str, value: Sequence[float]) -> np.ndarray:
    """A finite, non-zero 4-vector, returned normalised; ValueError naming ``name`` otherwise."""
    q = _finite_array(name, value, (4,), "a finite quaternion [x, y, z, w]")
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise ValueError(f"{name}: quaternion has zero norm")
    return q / n


def check_matrix3(name: str, value: Sequence[Sequence[float]]) -> np.ndarray:
    """A finite 3x3 matrix as a float array; ValueError naming ``name`` otherwise."""
    return _finite_array(name, value, (3, 3), "a finite 3x3 matrix")


def _finite_floats(name: str, value: Sequence[float], n: int, what: str) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats, without numpy; ValueError "expected ``what``"."""
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        v = tuple(map(float, value.tolist() if isinstance(value, np.ndarray) else value))
    except (TypeError, ValueError):
        v = ()
    if len(v) != n or not all(map(math.isfinite, v)):
        raise ValueError(f"{name}: expected {what}, got {value!r}")
    return v


def check_vector3_f(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    """:func:`check_vector3` without numpy: a finite 3-vector as a tuple of floats."""
    return _finite_floats(name, value, 3, "three finite numbers")      # type: ignore[return-value]


def check_quaternion_f(name: str, value: Sequence[float]) -> tuple[float, float, float, float]:
    """:func:`check_quaternion` without numpy: the normalised quaternion as a tuple of floats."""
    x, y, z, w = _finite_floats(name, value, 4, "a finite quaternion [x, y, z, w]")
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-9:
        raise ValueError(f"{name}: quaternion has zero norm")
    return (x / n, y / n, z / n, w / n)
