"""The rotors' angles inside a gyrostat's last step, for the 5 ms encoder frames (plant/dynamics.py).

A step records its start time ``t0``, length ``h``, the rotors' start angles ``theta0`` and speeds
``Omega0``, end speeds ``Omega1`` and unwrapped angle advances ``D``; an angle inside the step is the
cubic Hermite through its ends: with ``s = (t - t0)/h``,
``theta = theta0 + (3 s^2 - 2 s^3) D + h ((s^3 - 2 s^2 + s) Omega0 + (s^3 - s^2) Omega1)``, exact for
constant acceleration and continuous across steps.  The C twin (plant/c/gyrostat.c) keeps the same
six fields in its state and writes them back here (plant/c/__init__.py).
"""
from __future__ import annotations

import math
from typing import Sequence


class RotorSegment:
    """The last step of three rotors: angles rad (wrapped to [0, 2 pi)), speeds rad/s, times s."""

    __slots__ = ("t0", "h", "th0", "om0", "dth", "om1")

    def __init__(self, t_s: float, wheel_angle_rad: Sequence[float], wheel_speed_rad_s: Sequence[float]) -> None:
        """No step yet: :meth:`angle_at` gives the current angles."""
        self.t0 = t_s
        self.h = 0.0
        self.th0 = list(wheel_angle_rad)
        self.om0 = list(wheel_speed_rad_s)
        self.dth = [0.0, 0.0, 0.0]
        self.om1 = list(wheel_speed_rad_s)

    def record(self, t0: float, h: float, th0: list[float], om0: list[float], th1: Sequence[float],
               om1: Sequence[float]) -> None:
        """A step of ``h`` from ``t0``: start angles and speeds, end angles (wrapped) and speeds.

        The advance ``D`` is unwrapped next to the trapezoid's ``(Omega0 + Omega1) h / 2``.
        """
        self.t0, self.h, self.th0, self.om0 = t0, h, th0, om0
        self.om1 = list(om1)
        for i in range(3):
            guess = 0.5 * (om0[i] + om1[i]) * h      # the advance, unwrapped near the trapezoid
            d = (th1[i] - th0[i] - guess + math.pi) % math.tau - math.pi
            self.dth[i] = guess + d

    def angle_at(self, i: int, t_s: float, wheel_angle_rad: Sequence[float]) -> float:
        """Rotor ``i``'s angle at ``t_s``, clamped to the step; before any step, ``wheel_angle_rad[i]``."""
        h = self.h
        if h <= 0.0:
            return wheel_angle_rad[i]
        s = (t_s - self.t0) / h
        s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
        s2 = s * s
        s3 = s2 * s
        th = (self.th0[i] + (3.0 * s2 - 2.0 * s3) * self.dth[i]
              + h * ((s3 - 2.0 * s2 + s) * self.om0[i] + (s3 - s2) * self.om1[i]))
        return th % math.tau


__all__ = ["RotorSegment"]
