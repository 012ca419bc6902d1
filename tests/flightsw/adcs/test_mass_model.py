"""The control flies the mass model the estimator has learnt: the configured inertia with the EKF's
inertia states' moment errors (to 0.1 %), and the configured one while the EKF has none."""
import numpy as np

from bus.catalogue import default_catalogue
from flightsw.adcs.modes import IMAGING
from tools import scenario
from tools.composition.flight_system import build_flight


def _app(overrides=None):
    _, app = build_flight(default_catalogue(), scenario.load("mission", overrides))
    app.ekf.initialise([0.0, 0.0, 0.0, 1.0], np.zeros(3))
    return app


def test_the_controller_and_the_propagator_use_the_learnt_moments():
    app = _app()
    assert app.ekf.has_inertia_states
    configured = np.diag(app.inertia).copy()
    app.ekf._e = np.array([0.0512, -0.0304, 0.0])          # as a slew would have taught it
    j = np.array(app.control.controller(IMAGING, 0.1, app.estimation.mass_model()).params.inertia_sbc_kgm2)
    assert np.allclose(np.diag(j), configured * [1.051, 0.970, 1.0], rtol=0, atol=1e-12)
    assert np.allclose(app.estimation.mass_model(), j)


def test_without_inertia_states_the_configured_model_is_flown():
    app = _app({"adcs": {"EKF_J_NOISE": 0.0}})
    assert not app.ekf.has_inertia_states
    assert np.array_equal(app.estimation.mass_model(), app.inertia)
