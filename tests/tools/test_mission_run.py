"""The mission metrics (tools/composition/mission_run.py) on synthetic attitudes whose answer is known analytically."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from flightsw.adcs import quaternion as quat
from tools.composition import mission_run as mr

ARCSEC_RAD = math.radians(1.0 / 3600.0)


def _target_track(n: int = 1200, dt: float = 0.05) -> tuple[list[np.ndarray], np.ndarray]:
    """A target frame turning at a constant 0.06 deg/s about a tilted target axis from a random
    attitude: its q_TI at 20 Hz over 60 s, and w_TI (target axes)."""
    rng = np.random.default_rng(7)
    w_t = np.radians(0.06) * np.array([0.2, -0.9, 0.4]) / np.linalg.norm([0.2, -0.9, 0.4])
    q = quat.normalise(rng.normal(size=4))
    out = []
    for _ in range(n):
        out.append(q)
        q = quat.propagate(q, w_t, dt)
    return out, w_t


@pytest.mark.parametrize("axis", [[1.0, 0.0, 0.0], [0.3, -0.5, 0.8]])
def test_a_constant_60_arcsec_rotation_offset_is_60_arcsec_of_pointing_error(axis):
    q_t, _ = _target_track()
    offset = quat.from_axis_angle(np.array(axis), 60.0 * ARCSEC_RAD)
    q_true = [quat.multiply(offset, q) for q in q_t]            # body = target turned by 60 arcsec
    err = [mr.pointing_error_rad(qb, qt) for qb, qt in zip(q_true, q_t)]
    assert np.allclose(np.array(err) / ARCSEC_RAD, 60.0, rtol=0, atol=1e-6)
    assert mr.pointing_error_rad(-q_true[0], q_t[0]) / ARCSEC_RAD == pytest.approx(60.0, abs=1e-6)   # -q: same attitude
    figures = mr.window_figures(err, np.zeros(len(err)), err)
    assert figures["pointing_error_arcsec_p95"] == figures["pointing_error_arcsec_max"] == 60.0
    assert figures["knowledge_error_arcsec_p95"] == 60.0


def test_the_target_rate_comes_into_body_axes():
    """Body = target turned 90 deg about x: A_BT maps the target's z axis onto the body's +y axis."""
    q_t = quat.normalise(np.array([0.1, 0.7, -0.2, 0.6]))
    q_b = quat.multiply(quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), math.pi / 2), q_t)
    assert np.allclose(mr.target_rate_body(q_b, q_t, [0.0, 0.0, 1e-3]), [0.0, 1e-3, 0.0], atol=1e-15)


def test_a_constant_rate_offset_is_that_stability():
    """The body follows the turning target with a constant 60 arcsec offset, so its rate is the target's
    in body axes; adding 5 arcsec/s about any axis gives 5 arcsec/s, and following exactly gives 0."""
    q_t, w_t = _target_track()
    offset = quat.from_axis_angle(np.array([0.3, -0.5, 0.8]), 60.0 * ARCSEC_RAD)
    q_true = [quat.multiply(offset, q) for q in q_t]
    w_follow = quat.to_dcm(offset) @ w_t                     # the target's rate in body axes: A_BT w_TI
    extra = 5.0 * ARCSEC_RAD * np.array([0.6, 0.0, -0.8])
    exact, offset_rate = [], []
    for qb, qt in zip(q_true, q_t):
        w_tb = mr.target_rate_body(qb, qt, w_t)
        exact.append(mr.stability_rad_s(w_follow, w_tb))
        offset_rate.append(mr.stability_rad_s(w_follow + extra, w_tb))
    assert max(exact) < 1e-15
    figures = mr.window_figures(np.zeros(len(q_t)), offset_rate, np.full(len(q_t), np.nan))
    assert figures["stability_arcsec_s_p95"] == figures["stability_arcsec_s_max"] == 5.0
    assert math.isnan(figures["knowledge_error_arcsec_p95"])          # no estimate at all: no figure


def test_window_figures_are_numpy_linear_p95_and_max_leaving_out_samples_without_an_estimate():
    ramp = np.arange(101.0) * ARCSEC_RAD                     # 0 .. 100 arcsec: p95 = 95 exactly
    know = np.concatenate([ramp, np.full(50, np.nan)])
    figures = mr.window_figures(ramp, ramp, know)
    assert figures == {"pointing_error_arcsec_p95": 95.0, "pointing_error_arcsec_max": 100.0,
                       "stability_arcsec_s_p95": 95.0, "stability_arcsec_s_max": 100.0,
                       "knowledge_error_arcsec_p95": 95.0}


def test_the_estimate_is_the_latest_q_est_propagated_from_its_epoch_with_w_est():
    app = SimpleNamespace(tlm={"Q_EST": None, "W_EST": None}, estimate_time_s=None)
    rec = mr.MissionRecorder(SimpleNamespace(spacecraft=SimpleNamespace(step_ticks=10)), app)
    assert rec._estimate_at(1.0) is None                               # before the EKF has an estimate
    app.tlm.update(Q_EST=[0.0, 0.0, 0.0, 1.0], W_EST=[0.0, 0.0, 1e-3])
    app.estimate_time_s = 0.95                                         # the estimate is of t = 0.95 s
    q = rec._estimate_at(1.45)
    assert np.allclose(q, [0.0, 0.0, math.sin(0.25e-3), math.cos(0.25e-3)], rtol=0, atol=1e-15)
    assert np.allclose(rec._estimate_at(0.95), [0.0, 0.0, 0.0, 1.0])


def test_orbit_knowledge_figures_are_the_largest_position_error_and_its_angle_at_the_earths_centre():
    _m = math
    ORBIT_SAMPLE_S, orbit_knowledge_figures = mr.ORBIT_SAMPLE_S, mr.orbit_knowledge_figures
    r0, w = 6.878e6, 1.1e-3

    def truth(t):                       # a circular orbit in the x-y plane
        return np.array([r0 * _m.cos(w * t), r0 * _m.sin(w * t), 0.0])

    class World:
        def snapshot(self, t):
            return SimpleNamespace(r_eci_m=truth(t))

    class Onboard:                      # along track behind by 10 m/s of the time, 300 m up at most
        def eci(self, t):
            lag = 10.0 * t / r0
            return truth(t - lag / w) * (1.0 + 300.0 / r0 * _m.sin(t / 100.0) ** 2), np.zeros(3)

    fig = orbit_knowledge_figures(Onboard(), World(), 100 * ORBIT_SAMPLE_S)
    end = 100 * ORBIT_SAMPLE_S
    assert fig["orbit_reference_error_arcsec_max"] == pytest.approx(10.0 * end / r0 * 206264.806, abs=0.01)
    assert 10.0 * end <= fig["orbit_knowledge_error_m_max"] <= _m.hypot(10.0 * end, 300.0) + 0.1
