"""Wheel health from telemetry alone: the friction torque each wheel is working against.

Motor model (plant/devices/wheel.py, docs/reference.md Fig. 4.5 numbers; the measured 8 s and 451 rad/s
already contain a healthy wheel's friction)::

    Iw dw/dt = Ts D - (Ts / w_nl) w - Tf,      Ts = Iw w_nl / tau = 4.97 mN m,  w_nl = 451 rad/s

Between two telemetry samples (speed w, duty D), dt apart, the extra friction torque is estimated
with the trapezoid rule over the interval and low-passed with time constant ``filter_s``::

    Tf = Ts (D0 + D1) / 2 - (Ts / w_nl) (w0 + w1) / 2 - Iw (w1 - w0) / dt        (N m)

A healthy wheel stays near Tf = 0 whatever it is commanded (the speed loop's duty is in D, a
saturated duty too). |Tf| grows with bearing wear (a raised Coulomb or viscous friction) and
reaches the stall torque when the rotor is seized and the loop drives full duty into it.
"""
from __future__ import annotations

import math

from bus.contract import TICK_S
from flightsw.adcs.control.attitude_control import WHEEL_INERTIA_KGM2 as ROTOR_INERTIA_KG_M2   # the one owner
from flightsw.checks import check_positive
NO_LOAD_SPEED_RAD_S = 451.0         # docs/reference.md Fig. 4.5: full duty, no load
TIME_CONSTANT_S = 8.0               # docs/reference.md Fig. 4.5
STALL_TORQUE_NM = ROTOR_INERTIA_KG_M2 * NO_LOAD_SPEED_RAD_S / TIME_CONSTANT_S
RPM = 2.0 * math.pi / 60.0


class WheelFrictionEstimator:
    """One wheel's filtered friction torque estimate (N m) from successive (tick, rpm, duty)."""

    def __init__(self, filter_s: float = 10.0) -> None:
        self.filter_s = check_positive("filter_s", filter_s)
        self.friction_nm = 0.0
        self._prev: tuple[int, float, float] | None = None

    def update(self, tick: int, speed_rpm: float, duty: float) -> float:
        """Add a telemetry sample (the tick it arrived, rpm, duty in [-1, 1]); returns the estimate."""
        prev = self._prev
        if prev is not None and tick <= prev[0]:
            return self.friction_nm                  # nothing new since the last call
        self._prev = (tick, speed_rpm, duty)
        if prev is None:
            return self.friction_nm
        dt = (tick - prev[0]) * TICK_S
        w0, w1 = prev[1] * RPM, speed_rpm * RPM
        ts = STALL_TORQUE_NM
        tf = ts * (prev[2] + duty) / 2 - ts / NO_LOAD_SPEED_RAD_S * (w0 + w1) / 2 \
            - ROTOR_INERTIA_KG_M2 * (w1 - w0) / dt
        a = 1.0 - math.exp(-dt / self.filter_s)
        self.friction_nm += a * (tf - self.friction_nm)
        return self.friction_nm
