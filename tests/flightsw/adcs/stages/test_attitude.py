"""The attitude control stage: one controller per parameter set and mass model, the approach rate
limit in IMAGING and TARGET, the reference it flew handed on with the command."""
import math

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from flightsw.adcs import quaternion as quat
from flightsw.adcs.modes import IMAGING, NOMINAL, TARGET
from tools import scenario
from tools.composition.flight_system import build_flight


@pytest.fixture
def app():
    return build_flight(default_catalogue(), scenario.load("mission"))[1]


def test_the_controller_is_kept_while_parameters_and_mass_model_hold(app):
    c = app.control
    j = app.inertia
    first = c.controller(NOMINAL, 0.1, j)
    assert c.controller(NOMINAL, 0.1, j) is first
    assert c.controller(NOMINAL, 0.1, j * 1.01) is not first
    app.set_param("CTRL_WN", 0.2)
    assert c.controller(NOMINAL, 0.1, j).params.natural_frequency_rad_s == 0.2


@pytest.mark.parametrize("mode, param", [(NOMINAL, "CTRL_MAX_RATE_DEG_S"), (IMAGING, "APPR_RATE_DEG_S"),
                                         (TARGET, "APPR_RATE_DEG_S")])
def test_the_slew_rate_limit_by_mode(app, mode, param):
    limit = app.control.controller(mode, 0.1, app.inertia).params.max_slew_rate_rad_s
    assert limit == pytest.approx(math.radians(app.params[param]))


def test_a_step_flies_the_reference_of_its_time_and_feeds_the_disturbance_forward(app):
    t = 1000.09
    target = app.reference_at(t, NOMINAL)
    q = quat.normalise(np.asarray(target.q_ti) + np.array([0.01, 0.0, 0.0, 0.0]))
    torque_i = np.array([1e-4, 0.0, 0.0])
    out = app.control.step(t, NOMINAL, q, np.zeros(3), np.zeros(3), 0.1, app.inertia, torque_i)
    assert np.array_equal(out.target.q_ti, target.q_ti)
    assert out.command.error_angle_rad == pytest.approx(quat.angle_rad(quat.error(target.q_ti, q)), rel=1e-6)
    app.set_param("CTRL_DIST_FF", 0)
    plain = app.control.step(t, NOMINAL, q, np.zeros(3), np.zeros(3), 0.1, app.inertia, torque_i)
    # the wheels take the disturbance: motor torque = -(N - T_d) on the wheel axes
    d = quat.to_dcm(q) @ torque_i
    assert np.allclose(out.command.body_torque_nm, plain.command.body_torque_nm - d, atol=1e-12)
