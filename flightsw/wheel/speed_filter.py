"""The 95 % recursive average filter on the encoder speed, in Q16 counts per 5 ms.

    y[n] = 0.95 y[n-1] + 0.05 x[n]   computed as   y += round((x * 2**16 - y) / 20)

Exact coefficient 1/20, one rounding per step. Time constant -5 ms / ln 0.95 = 97.5 ms; the
quantisation noise of x shrinks by sqrt(0.05 / 1.95) = 0.16 (docs/reference.md). Fixed-point error:
each step adds at most 1/2 LSB (2**-17 count), and the filter sums past errors with weights
0.95**k, so |y - y_exact| <= 0.5 / 0.05 = 10 LSB = 1.5e-4 counts/5 ms = 4.5e-4 rpm.
"""
from __future__ import annotations

from flightsw.fixedpoint import INT32_MAX, INT32_MIN

Q = 16                  # y is Q16 counts per 5 ms
DIVISOR = 20            # 1 / (1 - 0.95)
HALF_DIVISOR = DIVISOR // 2


class SpeedFilter:
    __slots__ = ("y",)

    def __init__(self, y_q16: int = 0) -> None:
        self.y = y_q16

    def update(self, delta_counts: int) -> int:
        """Feed one 5 ms difference (counts); returns the filtered speed in Q16 counts/5 ms.

        saturate(y + div_round(x * 2**16 - y, 20), 32), written out (it runs 200 times a second per
        wheel); test_speed_filter.py checks it against the exact rational filter."""
        n = (delta_counts << Q) - self.y
        y = self.y + ((n + HALF_DIVISOR) // DIVISOR if n >= 0 else -((HALF_DIVISOR - n) // DIVISOR))
        self.y = y = INT32_MAX if y > INT32_MAX else INT32_MIN if y < INT32_MIN else y
        return y


