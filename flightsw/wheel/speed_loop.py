"""The 100 ms wheel speed loop: an I-P controller in velocity form, designed on the integrator.

Plant (docs/reference.md): duty u (fraction) to speed w is first order, gain K = 451 rad/s at full duty,
tau = 8 s. With Tw = 0.1 s << tau the loop sees an integrator, w[k+1] = w[k] + b u[k],
b = K Tw / tau = 5.64 rad/s per unit duty per sample. The 95 % filter is not negligible: seen
every 100 ms it is y[k+1] = a y[k] + (1 - a) w[k], a = 0.95**20 = 0.358, so the design plant is

    P(z) F(z) = b / (z - 1) * (1 - a) / (z - a)

Controller (velocity form, proportional on measurement so a reference step has no zero to
overshoot through; the accumulator *is* the output, so clamping it is the anti-windup):

    u[k] = sat( u[k-1] - Kp (y[k] - y[k-1]) + Ki (r[k] - y[k]) ),  |u| <= 1023 counts

Characteristic polynomial (z-1)^2 (z-a) + b(1-a)((Kp+Ki) z - Kp); the z^2 term is fixed, so two
gains place a dominant pair at s = -zeta wn +- j wn sqrt(1-zeta^2), zeta = 0.9, wn = 2.0 rad/s,
and the third pole falls at z = 2 + a - 2 Re(z1) = 0.694. That gives
Kp = 0.0348 duty per rad/s and Ki = 0.00283 duty per rad/s per sample; loop crossover 2.1 rad/s,
phase margin 45 deg, gain margin 13.0 dB (with the integer gains below; the 10 ms transport delay of
the lockstep bus costs another 1.2 deg). tests/flightsw/wheel/test_speed_loop.py recomputes them.

Fixed point: y and r are Q16 counts per 5 ms (1 count/5 ms = 0.3068 rad/s), u is Q16 PWM counts
(1023 = full duty). Gains are Q8 PWM counts per count/5 ms:
KP_Q8 = round(Kp * 1023 * 0.3068 * 256) = 2797, KI_Q8 = round(Ki * 1023 * 0.3068 * 256) = 227.
Products reach 2**40 (a 64-bit multiply on the target); the accumulator is clamped to +-1023 * 2**16.
Large steps are torque limited: at full duty the wheel accelerates at (K - w)/tau, 43 rad/s^2 at
1000 rpm, so a 1000 rpm step from 1000 rpm takes tau ln((K - w0)/(K - w1)) = 2.9 s at best.
"""
from __future__ import annotations

from bus.contract import PWM_FULL_SCALE
from flightsw.fixedpoint import saturate_sym, shift_round

KP_Q8 = 2797
KI_Q8 = 227
GAIN_Q = 8
DUTY_MAX = PWM_FULL_SCALE    # 10-bit PWM magnitude (RW_PWM DUTY, bus/contract.py)
U_Q = 16
U_MAX_Q16 = DUTY_MAX << U_Q


class SpeedLoop:
    """One wheel's speed controller state (preallocated; bounded work per call)."""

    __slots__ = ("u", "y_prev", "kp", "ki", "saturated")

    def __init__(self, kp_q8: int = KP_Q8, ki_q8: int = KI_Q8) -> None:
        self.kp, self.ki = kp_q8, ki_q8
        self.u = 0
        self.y_prev = 0
        self.saturated = False

    def reset(self, y_q16: int, duty: int) -> None:
        """Bumpless start from the present speed and duty (mode change)."""
        self.y_prev = y_q16
        self.u = saturate_sym(duty << U_Q, U_MAX_Q16)

    def update(self, ref_q16: int, y_q16: int) -> int:
        """One 100 ms step: returns the signed duty in PWM counts, [-1023, 1023]."""
        du = shift_round(self.ki * (ref_q16 - y_q16) - self.kp * (y_q16 - self.y_prev), GAIN_Q)
        self.y_prev = y_q16
        u = self.u + du
        self.saturated = u > U_MAX_Q16 or u < -U_MAX_Q16
        self.u = saturate_sym(u, U_MAX_Q16)
        return saturate_sym(shift_round(self.u, U_Q), DUTY_MAX)
