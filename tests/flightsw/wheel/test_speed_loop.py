"""The speed loop: its design recomputed, its margins, and the fixed-point loop bounded by a
floating-point reference model of the same loop."""
import math

import numpy as np
import pytest

from flightsw.wheel.encoder import Encoder
from flightsw.wheel.speed_filter import SpeedFilter
from flightsw.wheel.speed_loop import KI_Q8, KP_Q8, SpeedLoop
from plant.devices.wheel import BenchWheel, WheelParams

K, TAU, TW, DT = 451.0, 8.0, 0.1, 0.005          # docs/reference.md
A = 0.95 ** 20
B = K * TW / TAU
COUNT_RAD_S = 2 * math.pi / 4096 / DT             # rad/s per count per 5 ms
GAIN_SCALE = 1023 * COUNT_RAD_S * 256             # duty/(rad/s) -> Q8 PWM counts per count/5 ms


def placed_gains(zeta=0.9, wn=2.0):
    r, th = math.exp(-zeta * wn * TW), wn * math.sqrt(1 - zeta ** 2) * TW
    p1 = complex(r * math.cos(th), r * math.sin(th))
    p3 = 2 + A - 2 * p1.real
    g = B * (1 - A)
    kp = ((abs(p1) ** 2) * p3 - A) / g
    ki = (abs(p1) ** 2 + 2 * p1.real * p3 - (1 + 2 * A)) / g - kp
    return kp, ki


def margins(kp, ki, delay_s=0.0):
    w = np.logspace(-2, math.log10(math.pi / TW * 0.999), 40000)
    z = np.exp(1j * w * TW)
    loop = ((kp + ki) * z - kp) / (z - 1) * B / (z - 1) * (1 - A) / (z - A) * np.exp(-1j * w * delay_s)
    mag, ph = np.abs(loop), np.unwrap(np.angle(loop))
    pm = 180 + math.degrees(ph[np.argmin(abs(mag - 1))])
    gm = -20 * math.log10(mag[np.argmin(abs(np.degrees(ph) + 180))])
    return pm, gm


def test_integer_gains_are_the_placed_poles():
    kp, ki = placed_gains()
    assert KP_Q8 == round(kp * GAIN_SCALE)
    assert KI_Q8 == round(ki * GAIN_SCALE)


def test_margins_of_the_integer_gains():
    pm, gm = margins(KP_Q8 / GAIN_SCALE, KI_Q8 / GAIN_SCALE, delay_s=0.010)
    assert pm > 40 and gm > 10


def test_closed_loop_poles_inside_unit_circle():
    kp, ki = KP_Q8 / GAIN_SCALE, KI_Q8 / GAIN_SCALE
    g = B * (1 - A)
    poly = np.polyadd(np.polymul(np.polymul([1, -1], [1, -1]), [1, -A]), g * np.array([kp + ki, -kp]))
    assert max(abs(np.roots(poly))) < 0.9


class FloatLoop:
    """Reference: the same filter and I-P law in floating point, ideal gains, duty rounded to 10 bits."""

    def __init__(self, y0=0.0, u0=0.0):
        self.kp, self.ki = placed_gains()
        self.y, self.y_prev, self.u = y0, y0, u0

    def filter(self, delta_counts):
        self.y = 0.95 * self.y + 0.05 * delta_counts * COUNT_RAD_S

    def update(self, ref_rad_s):
        self.u += -self.kp * (self.y - self.y_prev) + self.ki * (ref_rad_s - self.y)
        self.y_prev = self.y
        self.u = max(-1.0, min(1.0, self.u))
        return round(self.u * 1023)


def closed_loop(fixed: bool, r0_rpm: float, r1_rpm: float, seconds: float):
    """Plant + encoder + (fixed or float) filter and loop; returns speed (rpm) per 5 ms."""
    w0 = r0_rpm * 2 * math.pi / 60
    motor = BenchWheel(WheelParams(initial_speed_rad_s=w0))
    motor.duty = w0 / K
    enc, filt, loop, ref = Encoder(), SpeedFilter(), SpeedLoop(), FloatLoop()
    counts_per_tick = w0 / COUNT_RAD_S
    filt.y = round(counts_per_tick * 65536)
    loop.reset(filt.y, round(motor.duty * 1023))
    ref.y = ref.y_prev = w0
    ref.u = motor.duty
    r1_q16 = round(r1_rpm * 2 * (1 << 22) / 375)
    out, counter = [], 0
    for n in range(int(seconds / DT)):
        motor.step(DT)
        counter = (counter + 1) % 256
        delta = enc.update(motor.encoder_counts(), counter)
        if delta is not None:
            filt.update(delta)
            ref.filter(delta)
        if n % 20 == 19:
            duty = loop.update(r1_q16, filt.y) if fixed else ref.update(r1_rpm * 2 * math.pi / 60)
            motor.duty = duty / 1023
        out.append(motor.speed_rad_s * 60 / (2 * math.pi))
    return np.array(out)


@pytest.mark.parametrize("r0,r1", [(1000, 1100), (1000, 900), (1000, 2000)])
def test_fixed_point_loop_within_bound_of_float_reference(r0, r1):
    fx, fl = closed_loop(True, r0, r1, 12.0), closed_loop(False, r0, r1, 12.0)
    # Bound: gain rounding (KP 0.004 %, KI 0.17 %) moves the poles by < 1e-3, i.e. < 0.1 % of the
    # step; filter rounding <= 10 LSB Q16 (4.5e-4 rpm); accumulator rounding 2**-17 counts per
    # period. Encoder quantisation is common to both. So the transients agree within 0.5 % of the
    # step plus 0.2 rpm of quantisation-driven limit-cycle difference, and the steady means
    # within 0.05 rpm.
    assert np.max(np.abs(fx - fl)) <= 0.005 * abs(r1 - r0) + 0.2
    assert abs(fx[-1000:].mean() - fl[-1000:].mean()) <= 0.05


def test_saturation_and_anti_windup():
    loop = SpeedLoop()
    big = 1 << 30
    duties = [loop.update(big, 0) for _ in range(50)]
    assert duties[-1] == 1023 and loop.saturated
    # the accumulator was clamped: the first step back below the reference leaves saturation
    assert loop.update(-big, 0) < 1023
