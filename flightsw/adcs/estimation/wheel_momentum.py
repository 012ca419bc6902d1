"""The wheels' measured momentum against onboard time, from their telemetry.

Each RW_TLM carries the controller's filtered speed (flightsw/wheel/speed_filter.py: the 95 %
recursive average at 5 ms, time constant 97.5 ms), which trails a speed ramp by the filter's lag

    lag = T a / (1 - a) + T / 2 = 5 ms * 19 + 2.5 ms = 97.5 ms     (a = 0.95, T = 5 ms; the encoder
                                                                     speed is a one-tick difference)

so a speed received at onboard time t stands for the wheel at t - lag.  ``at(t)`` interpolates the
momentum h_w = Iw Omega (body axes, wheels along X, Y, Z) linearly between those points, holds it
before the first, and after the last extrapolates the last segment's slope for up to
``EXTRAPOLATE_S`` (the motor torque is commanded per 100 ms, so the latest slope is the best guess
of the speed not yet reported), holding it after that.
"""
from __future__ import annotations

import bisect
from collections import deque

import numpy as np

KEEP = 64          # points kept per wheel: 6.4 s of 10 Hz telemetry, more than one estimator cycle
EXTRAPOLATE_S = 0.3   # the lag plus two telemetry periods


class WheelMomentumHistory:
    def __init__(self, rotor_inertia_kgm2: float, lag_s: float) -> None:
        self.iw = float(rotor_inertia_kgm2)
        self.lag_s = float(lag_s)
        self._t: list[deque] = [deque(maxlen=KEEP) for _ in range(3)]
        self._w: list[deque] = [deque(maxlen=KEEP) for _ in range(3)]

    def note(self, axis: int, received_s: float, speed_rad_s: float) -> None:
        """A speed (rad/s) received at onboard time ``received_s``; a repeat of the last one is ignored."""
        t = received_s - self.lag_s
        ts = self._t[axis]
        if ts and t <= ts[-1]:
            return
        ts.append(t)
        self._w[axis].append(float(speed_rad_s))

    def _speed(self, axis: int, t: float) -> float:
        ts, ws = self._t[axis], self._w[axis]
        if not ts:
            return 0.0
        if t <= ts[0]:
            return ws[0]
        if t >= ts[-1]:
            if len(ts) < 2:
                return ws[-1]
            slope = (ws[-1] - ws[-2]) / (ts[-1] - ts[-2])
            return ws[-1] + slope * min(t - ts[-1], EXTRAPOLATE_S)
        i = bisect.bisect_right(ts, t)
        t0, t1 = ts[i - 1], ts[i]
        return ws[i - 1] + (ws[i] - ws[i - 1]) * (t - t0) / (t1 - t0)

    def at(self, t: float) -> np.ndarray:
        """h_w(t), N m s, body axes."""
        return self.iw * np.array([self._speed(a, t) for a in range(3)])
