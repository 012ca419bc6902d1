"""The 10 Hz control stage's knowledge between estimates: wheel momentum history, momentum
propagator, gravity-gradient model (flightsw/adcs/estimation/, flightsw/adcs/onboard/)."""
import math

import numpy as np
import pytest

from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.momentum_propagator import MomentumPropagator
from flightsw.adcs.estimation.wheel_momentum import EXTRAPOLATE_S, WheelMomentumHistory
from flightsw.adcs.onboard.gravity_gradient import GM_M3_S2, gravity_gradient_torque

J = np.diag([0.40, 0.45, 0.30])
IW = 88.1e-6


def test_history_shifts_by_the_lag_interpolates_and_extrapolates_a_little():
    h = WheelMomentumHistory(IW, lag_s=0.1)
    h.note(0, 1.0, 100.0)
    assert h.at(5.0)[0] == pytest.approx(IW * 100.0)                    # one point: held
    h.note(0, 1.1, 110.0)
    h.note(0, 1.1, 999.0)                 # a repeat of the same reception is ignored
    assert h.at(0.95)[0] == pytest.approx(IW * 105.0)
    assert h.at(0.0)[0] == pytest.approx(IW * 100.0)
    assert h.at(1.1)[0] == pytest.approx(IW * 120.0)                    # the ramp goes on ...
    assert h.at(5.0)[0] == pytest.approx(IW * (110.0 + 100.0 * EXTRAPOLATE_S))   # ... for a while
    assert h.at(0.95)[1] == 0.0


def _spin_truth(q0, w0, h_w_fn, t_end, dt=1e-4):
    """Reference: Euler's equations with the wheels, J w' = -w x (J w + h) - h', RK4 on w, q exact."""
    q, w, t = q0.copy(), w0.copy(), 0.0
    jinv = np.linalg.inv(J)

    def f(t, w):
        h = h_w_fn(t)
        hd = (h_w_fn(t + 1e-6) - h_w_fn(t - 1e-6)) / 2e-6
        return jinv @ (-np.cross(w, J @ w + h) - hd)
    while t < t_end - 1e-12:
        k1 = f(t, w); k2 = f(t + dt / 2, w + dt / 2 * k1); k3 = f(t + dt / 2, w + dt / 2 * k2); k4 = f(t + dt, w + dt * k3)
        w_new = w + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q = quat.propagate(q, 0.5 * (w + w_new), dt)
        w, t = w_new, t + dt
    return q, w


def test_propagator_follows_the_body_while_the_wheels_spin_up():
    # a wheel ramp of 2 mN m for 1 s and a tumbling body: the propagator knows only h_w(t)
    def h_w(t):
        return np.array([2e-3 * t, -1e-3 * t, 5e-4 * t]) + np.array([0.01, 0.0, -0.005])
    q0 = quat.normalise(np.array([0.1, -0.2, 0.3, 0.9]))
    w0 = np.radians([0.5, -0.3, 0.8])
    prop = MomentumPropagator(J)
    prop.seed(0.0, q0, w0, h_w(0.0), np.zeros(3))
    q, w = prop.advance(1.0, h_w)
    q_ref, w_ref = _spin_truth(q0, w0, h_w, 1.0)
    assert quat.angle_rad(quat.error(q_ref, q)) < math.radians(0.1 / 3600)   # 0.1 arcsec over 1 s
    assert np.linalg.norm(w - w_ref) < 1e-7
    # without the wheels' momentum change the rate would be off by about 2e-3 N m s / 0.4 kg m^2
    assert np.linalg.norm(w - w0) > 1e-3


def test_known_torque_changes_the_momentum():
    prop = MomentumPropagator(J)
    prop.seed(0.0, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 3e-4]))
    _, w = prop.advance(0.1, lambda t: np.zeros(3))
    assert w[2] == pytest.approx(3e-4 * 0.1 / 0.30, rel=1e-3)


def test_gravity_gradient_matches_the_formula_and_vanishes_on_principal_axes():
    r = np.array([6878e3, 0.0, 0.0])
    q_principal = np.array([0.0, 0.0, 0.0, 1.0])
    assert np.allclose(gravity_gradient_torque(q_principal, r, J), 0.0, atol=1e-15)
    q = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), math.radians(30.0))
    r_b = quat.to_dcm(q) @ r
    expected = 3 * GM_M3_S2 / np.linalg.norm(r) ** 3 * np.cross(r_b / 6878e3, J @ (r_b / 6878e3))
    got = gravity_gradient_torque(q, r, J)
    assert np.allclose(got, expected, rtol=1e-12)
    assert 1e-8 < abs(got[2]) < 1e-6               # of order 1e-7 N m at 500 km (module docstring)
