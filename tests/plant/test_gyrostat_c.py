"""The gyrostat's C twin (plant/c/gyrostat.c) gives the Python step's bits: the state after every
step and the Hermite wheel angles inside it, over random torques, inertia products, wheel axes and
forcing options, and the state after 20,000 steps of a spinning body with the mission's forcing."""
from __future__ import annotations

import math
import random

import pytest

from plant import c as twins
from plant.dynamics import Gyrostat, GyrostatParameters
from plant.wheel_disturbances import WheelDisturbanceConfig

pytestmark = pytest.mark.skipif(twins.available() is not None, reason=f"C twins: {twins.available()}")

J = ((0.40, 0.012, -0.021), (0.012, 0.45, 0.004), (-0.021, 0.004, 0.30))
TILTED = ((1.0, 0.0, 0.0), (0.0, math.cos(0.3), math.sin(0.3)), (0.0, -math.sin(0.3), math.cos(0.3)))
FORCING = WheelDisturbanceConfig(static_imbalance_enabled=True, dynamic_imbalance_enabled=True,
                                 torque_ripple_enabled=True, dynamic_phase_rad=(0.1, -0.7, 2.0),
                                 ripple_phase_rad=(0.3, 0.0, -1.1))
CASES = {
    "no forcing": GyrostatParameters(inertia_sbc_kgm2=J),
    "step-mean forcing": GyrostatParameters(inertia_sbc_kgm2=J, wheel_axes_sbc=TILTED, wheel_disturbances=FORCING,
                                            resolve_wheel_forcing=False),
    "ripple with torque": GyrostatParameters(
        wheel_disturbances=WheelDisturbanceConfig(torque_ripple_enabled=True, ripple_scales_with_torque=True),
        resolve_wheel_forcing=False, step_s=0.01),
    "body held": GyrostatParameters(body_held=True, wheel_disturbances=FORCING),
}


def _pair(params: GyrostatParameters) -> tuple[Gyrostat, Gyrostat]:
    start = dict(q_bi=(0.1, -0.2, 0.3, 0.9), w_bi_sbc=(0.03, -0.02, 0.05), wheel_speed_rad_s=(310.0, -150.0, 2.0),
                 wheel_angle_rad=(1.0, 5.0, 0.0))
    return Gyrostat(params, compiled=False, **start), Gyrostat(params, compiled=True, **start)


def _state(g: Gyrostat) -> tuple:
    return (g.q_bi, g.w_bi_sbc, g.wheel_speed_rad_s, g.wheel_angle_rad, g.t_s)


@pytest.mark.parametrize("name", CASES)
def test_every_step_and_wheel_angle_is_bit_identical(name):
    py, c = _pair(CASES[name])
    assert c.compiled and not py.compiled
    rng = random.Random(name)
    for _ in range(2000):
        tau_m = [rng.uniform(-5e-3, 5e-3) for _ in range(3)]
        tau_e = [rng.uniform(-1e-5, 1e-5) for _ in range(3)]
        dt = rng.choice((None, 0.005, 0.1))
        py.step(tau_m, tau_e, dt)
        c.step(tau_m, tau_e, dt)
        assert _state(c) == _state(py)
        for i in range(3):
            t = py.t_s - rng.uniform(-0.01, 0.11)          # inside the step, and clamped outside it
            assert c.wheel_angle_at(i, t) == py.wheel_angle_at(i, t) == c._c.wheel_angle_at(i, t)


def test_a_long_forced_spin_stays_bit_identical():
    py, c = _pair(CASES["step-mean forcing"])
    for k in range(20_000):
        tau = (1e-3 * math.sin(k * 1e-3), -2e-3, 5e-4)
        py.step(tau, (1e-7, 0.0, -1e-7))
        c.step(tau, (1e-7, 0.0, -1e-7))
    assert _state(c) == _state(py) and abs(c.w_bi_sbc[2] - 0.05) > 1e-6      # it moved


def test_a_torque_callback_or_resolved_forcing_takes_the_python_step():
    params = GyrostatParameters(wheel_disturbances=FORCING, resolve_wheel_forcing=True)
    assert not Gyrostat(params).compiled
    with pytest.raises(ValueError, match="resolve_wheel_forcing"):
        Gyrostat(params, compiled=True)
    py, c = _pair(CASES["no forcing"])
    fn = lambda t, q, w: (1e-6 * t, 0.0, 0.0)          # noqa: E731
    py.step((1e-3, 0.0, 0.0), torque_ext_fn=fn)
    c.step((1e-3, 0.0, 0.0), torque_ext_fn=fn)
    assert _state(c) == _state(py)


def test_the_default_uses_the_twin_only_where_it_saves_time():
    assert Gyrostat(CASES["no forcing"]).compiled
    assert not Gyrostat(CASES["body held"]).compiled
