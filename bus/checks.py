"""The one finite-number check every side uses for its arguments and parameters.

It lives in ``bus/`` because that is the one package ``flightsw/``, ``plant/`` and ``tools/`` may all
import (docs/design.md). ``is_finite_real`` is the test (callers keep their own message where a test or a
user reads it); ``finite`` is the test with the standard message, returning the value as a float.
A real number is any ``numbers.Real`` (int, float, numpy scalars) but not a bool.
"""
from __future__ import annotations

import math
import numbers


def is_finite_real(value, lo: float | None = None, hi: float | None = None, *,
                   lo_open: bool = False, hi_open: bool = False) -> bool:
    """True if ``value`` is a finite real number (not a bool) in the bounds given (inclusive unless open)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        return False
    if lo is not None and (value <= lo if lo_open else value < lo):
        return False
    return hi is None or (value < hi if hi_open else value <= hi)


def finite(name: str, value, minimum: float | None = None, maximum: float | None = None, *,
           lo_open: bool = False) -> float:
    """``value`` as a float if it is a finite real number in the bounds, else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name}: {value!r} must be a finite real number")
    if not is_finite_real(value, minimum, maximum, lo_open=lo_open):
        if maximum is None:
            raise ValueError(f"{name}: {value!r} must be {'>' if lo_open else '>='} {minimum}")
        raise ValueError(f"{name}: {value!r} must be in {'(' if lo_open else '['}{minimum}, {maximum}]")
    return float(value)
