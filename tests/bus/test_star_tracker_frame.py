"""The star tracker's sensor frame (bus/star_tracker_frame.py), the one both sides build from the boresight."""
import math

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from bus.star_tracker_frame import NOMINAL_BORESIGHT_SBC, sensor_from_body


def test_sensor_frame_is_right_handed_with_z_on_the_boresight(angle_deg):
    m = sensor_from_body()
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-12) and np.linalg.det(m) == pytest.approx(1.0)
    assert np.allclose(m[2], NOMINAL_BORESIGHT_SBC)
    assert np.allclose(m, [[1, 0, 0], [0, -1 / math.sqrt(2), -1 / math.sqrt(2)],
                           [0, 1 / math.sqrt(2), -1 / math.sqrt(2)]])     # body X projected on the image plane
    assert angle_deg(m[2], [0, 1, 0]) == pytest.approx(45.0) and angle_deg(m[2], [0, 0, -1]) == pytest.approx(45.0)
    m2 = sensor_from_body([1.0, 0.0, 0.001])                   # within 1 deg of body X: the fallback reference
    assert np.allclose(m2 @ m2.T, np.eye(3), atol=1e-12) and np.linalg.det(m2) == pytest.approx(1.0)
    assert abs(m2[0] @ [0.0, 1.0, 0.0]) > 0.999


@pytest.mark.parametrize("b", [(0.0, 0.0, 0.0), (1.0, float("nan"), 0.0), (1.0, 0.0)])
def test_a_boresight_that_is_no_direction_is_refused(b):
    with pytest.raises(ValueError, match="must be a finite non-zero 3-vector"):
        sensor_from_body(b)


@pytest.mark.parametrize("b", [[0.0, 1.0, -1.0], [1.0, 0.0, 0.001], [0.3, -0.2, 0.9], [0.0, 0.0, -1.0]])
def test_the_flight_driver_and_the_tracker_build_the_one_frame(b):
    from flightsw.drivers.star_tracker import StarTrackerDriver
    from plant.devices.star_tracker import StarTrackerNode, StarTrackerParams
    from plant.truth import Truth
    catalogue = default_catalogue()
    node = StarTrackerNode(catalogue, StarTrackerParams(boresight_sbc=tuple(b)), Truth(), np.random.default_rng(0),
                           period_ticks=100).model
    drv = StarTrackerDriver(catalogue, boresight_sbc=b)
    assert np.array_equal(drv.m_sb, node.m_sb) and np.array_equal(node.m_sb, sensor_from_body(b))
