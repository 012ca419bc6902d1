"""The one finite-number check (bus/checks.py)."""
import math

import numpy as np
import pytest

from bus.checks import finite, is_finite_real


@pytest.mark.parametrize("value, bounds, ok", [
    (1.0, {}, True), (np.float64(2.5), {}, True), (np.int64(3), {"lo": 0}, True),
    (True, {}, False), ("1.0", {}, False), (math.nan, {}, False), (math.inf, {}, False), (None, {}, False),
    (0.0, {"lo": 0.0}, True), (0.0, {"lo": 0.0, "lo_open": True}, False),
    (1.0, {"hi": 1.0}, True), (1.0, {"hi": 1.0, "hi_open": True}, False), (5.1, {"lo": -5, "hi": 5}, False),
])
def test_is_finite_real(value, bounds, ok):
    assert is_finite_real(value, **bounds) is ok


def test_finite_names_the_argument():
    assert finite("x", 2) == 2.0 and isinstance(finite("x", 2), float)
    with pytest.raises(ValueError, match=r"^gain: nan must be a finite real number$"):
        finite("gain", math.nan)
    with pytest.raises(ValueError, match=r"^gain: -1 must be >= 0$"):
        finite("gain", -1, 0)
    with pytest.raises(ValueError, match=r"^gain: 0 must be in \(0, 1\]$"):
        finite("gain", 0, 0, 1, lo_open=True)
