"""The estimation stage: the q-method starts the EKF from two vectors, each later sample group is
fused at its own tick, the estimate seeds the 10 Hz propagator, FDIR's re-initialisation starts over."""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from flightsw.adcs import quaternion as quat
from flightsw.adcs.app import AdcsApp
from flightsw.adcs.estimation.measurement_model import VectorMeasurement, attitude_error_rad
from flightsw.adcs.estimation.wheel_momentum import WheelMomentumHistory
from flightsw.adcs.stages.estimation import EstimationStage

Q_TRUE = quat.normalise(np.array([0.1, -0.2, 0.3, 0.9]))
REFS = {"MAG": np.array([0.3, 0.5, -0.8]), "FSS": np.array([1.0, 0.2, 0.1])}


def stage():
    events = []
    field = SimpleNamespace(b_eci_nt=lambda t: np.array([2e4, 1e4, -3e4]))
    p = {q.name: q.default for q in AdcsApp.PARAMS}
    est = EstimationStage(np.diag([0.4, 0.45, 0.3]), field, WheelMomentumHistory(1e-4, 0.0975), p,
                          lambda t, name, **kw: events.append((name, kw)))
    return est, events


def group(tick):
    a = quat.to_dcm(Q_TRUE)
    return tick, [VectorMeasurement(a @ r, r, 1e-3, name) for name, r in REFS.items()]


def cycle(rec, tick, groups):
    return replace(rec.inputs(tick=tick), orbit=SimpleNamespace(r_eci_m=np.array([7e6, 0.0, 0.0])),
                   meas=[group(k) for k in groups])


def run(est, x):
    steps = est.run(x, "SAFE", np.zeros(3))
    n = 0
    while True:
        try:
            next(steps)
            n += 1
        except StopIteration as done:
            return done.value, n


def test_the_q_method_starts_the_ekf_and_the_propagator_is_seeded(rec):
    est, events = stage()
    gated, steps = run(est, cycle(rec, 190, [160, 180]))
    assert gated is None and steps == 0
    assert events == [("EST_INIT", {"source": "FSS+MAG"})]
    assert est.ekf.initialised and np.linalg.norm(attitude_error_rad(est.ekf.q_bi, Q_TRUE)) < 1e-9
    assert est.ekf_tick == 180 and est.estimate_time_s == pytest.approx(0.9)
    assert est.propagator.seeded and est.propagator.t_s == pytest.approx(0.9)


def test_each_group_is_one_step_fused_at_its_tick(rec):
    est, _ = stage()
    run(est, cycle(rec, 190, [160, 180]))
    gated, steps = run(est, cycle(rec, 390, [360, 380]))
    assert (gated, steps) == (0, 2) and est.ekf_tick == 380
    gated, steps = run(est, cycle(rec, 590, []))            # nothing new: propagated to the cycle's tick
    assert (gated, steps) == (0, 0) and est.ekf_tick == 590


def test_one_vector_does_not_start_it(rec):
    est, events = stage()
    x = cycle(rec, 190, [180])
    run(est, replace(x, meas=[(180, x.meas[0][1][:1])]))
    assert not est.ekf.initialised and events == [] and not est.propagator.seeded


def test_reinitialise_forgets_the_estimate(rec):
    est, _ = stage()
    run(est, cycle(rec, 190, [160, 180]))
    est.reinitialise()
    assert not est.ekf.initialised and est.ekf_tick is None and est.estimate_time_s is None
    assert not est.propagator.seeded
    assert np.array_equal(est.mass_model(), est.inertia)
