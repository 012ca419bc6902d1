"""The reference sampled once per control step: the target at the step's time, the feed-forward's
central difference with its later sample kept for the next step, cut at the window's end."""
import numpy as np
import pytest

from bus.catalogue import default_catalogue
from flightsw.adcs.modes import IMAGING, NOMINAL, SAFE, TARGET
from tools import scenario
from tools.composition.flight_system import build_flight

P = 0.1


@pytest.fixture(scope="module")
def app():
    return build_flight(default_catalogue(), scenario.load("mission"))[1]


def fresh(app):
    """A reference sampler of its own, with nothing kept."""
    from flightsw.adcs.stages.attitude_reference import AttitudeReference
    return AttitudeReference(app.orbit, app.sun, app.modes)


def central(r, t, mode, lead):
    w = [np.asarray(r.at(t + lead + s * 0.5 * P, mode).w_ti_t) for s in (-1, 1)]
    return (w[1] - w[0]) / P


@pytest.mark.parametrize("mode, t", [(NOMINAL, 1000.09), (IMAGING, 6300.09), (TARGET, 7200.09)])
def test_the_sample_is_the_reference_at_t_and_the_central_difference_ahead(app, mode, t):
    r = fresh(app)
    s = r.sample(t, mode, 1.0, P)
    target = r.at(t, mode)
    assert np.array_equal(s.target.q_ti, target.q_ti) and np.array_equal(s.target.w_ti_t, target.w_ti_t)
    assert np.array_equal(s.dw_ti_t, central(r, t, mode, 1.0))
    assert np.abs(s.dw_ti_t).max() > 0.0


def test_each_step_after_the_first_computes_two_references_not_three(app):
    r = fresh(app)
    counts = []
    for k in range(6):
        before = r.computed
        s = r.sample(1000.09 + k * P, NOMINAL, 1.0, P)
        counts.append(r.computed - before)
        assert np.allclose(s.dw_ti_t, central(r, 1000.09 + k * P, NOMINAL, 1.0), rtol=1e-9, atol=1e-18)
    assert counts == [3, 2, 2, 2, 2, 2]


def test_a_mode_change_does_not_reuse_the_other_modes_sample(app):
    r = fresh(app)
    r.sample(6300.09, NOMINAL, 1.0, P)
    before = r.computed
    s = r.sample(6300.19, IMAGING, 1.0, P)
    assert r.computed - before == 3 and np.array_equal(s.dw_ti_t, central(r, 6300.19, IMAGING, 1.0))


def test_the_lead_is_cut_at_the_windows_end(app):
    w = app.modes.window(6579.0)
    t = w.end_s - 0.55                                  # 1 s ahead would be past the end
    s = fresh(app).sample(t, IMAGING, 1.0, P)
    assert np.array_equal(s.dw_ti_t, central(fresh(app), t, IMAGING, w.end_s - P - t))


def test_without_lead_the_difference_is_from_the_previous_step(app):
    r = fresh(app)
    first = r.sample(1000.09, NOMINAL, 0.0, P)
    assert not first.dw_ti_t.any()                     # nothing to difference yet
    second = r.sample(1000.19, NOMINAL, 0.0, P)
    expected = (np.asarray(second.target.w_ti_t) - np.asarray(first.target.w_ti_t)) / P
    assert np.array_equal(second.dw_ti_t, expected)


def test_safe_has_no_reference(app):
    assert fresh(app).at(100.0, SAFE) is None
