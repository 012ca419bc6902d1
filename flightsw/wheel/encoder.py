"""Encoder task (every 5 ms): speed from 12-bit angle differences, with wrap-around.

    delta[n] = wrap12(angle[n] - angle[n-1])      counts per 5 ms, in [-2048, 2047]

One count per 5 ms is 2 pi / 4096 / 0.005 s = 0.307 rad/s = 2.93 rpm (docs/reference.md); half a
revolution per sample (6000 rpm) is the aliasing limit. A difference is formed only between
consecutive samples (sample counter + 1); after a gap the angle is re-referenced instead, so a
lost frame never turns into a doubled speed.
"""
from __future__ import annotations

from bus.contract import ENCODER_BITS      # 12, RW_ENC ANGLE (bus/contract.py)

SAMPLE_COUNTER_BITS = 8
ANGLE_MASK = (1 << ENCODER_BITS) - 1
HALF_TURN = 1 << (ENCODER_BITS - 1)
COUNTER_MASK = (1 << SAMPLE_COUNTER_BITS) - 1


class Encoder:
    """Turns successive (angle, sample counter) readings into per-sample angle differences."""

    __slots__ = ("angle", "counter", "referenced", "gaps")

    def __init__(self) -> None:
        self.angle = 0
        self.counter = 0
        self.referenced = False
        self.gaps = 0

    def update(self, angle: int, counter: int) -> int | None:
        """Counts moved since the previous sample, or None when there is no valid previous one."""
        # wrap_unsigned(counter - last, 8) == 1 and wrap(angle - last, 12), written out: this runs
        # 200 times a second per wheel (fixedpoint.py's tests cover the same expressions)
        consecutive = self.referenced and (counter - self.counter) & COUNTER_MASK == 1
        delta = ((angle - self.angle + HALF_TURN) & ANGLE_MASK) - HALF_TURN if consecutive else None
        if self.referenced and not consecutive:
            self.gaps += 1
        self.angle, self.counter, self.referenced = angle, counter, True
        return delta
