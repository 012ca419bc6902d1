"""Torquer on-time scheduling: the seed's on-time scaling, rounding, direction-keeping saturation,
the coil-free magnetometer window, and agreement with the plant's torquer model."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flightsw.mtq.on_time import (
    OnTimeParams, coils_on, dipole_to_on_times, effective_dipole, in_clean_window, round_half_away,
)

P = OnTimeParams()


def test_defaults_are_the_seed_grid():
    assert P.steps_per_period == 100
    assert P.max_counts == 80
    assert P.clean_window_start_s == pytest.approx(0.8)
    assert P.max_effective_dipole_am2 == pytest.approx(1.6)


def test_seed_example_900_ms_of_2_am2_is_1_8_am2():
    # "2 A m^2 commanded for 900 ms of a 1 s period acts as 1.8 A m^2 for the whole second"
    assert effective_dipole((90, 0, 0), P) == pytest.approx([1.8, 0.0, 0.0])
    # ... and the unsaturated version of it inside the 80 % limit: 2 A m^2 for 450 ms is 0.9 A m^2
    cmd = dipole_to_on_times((0.9, 0.0, -0.9), P)
    assert cmd.counts == (45, 0, -45) and not cmd.saturated
    assert cmd.effective_dipole_am2 == pytest.approx((0.9, 0.0, -0.9))


def test_seed_example_90_counts_is_clipped_to_80():
    # m_max chosen so that 2 A m^2 asks for 90 counts: m_max = 2 / 0.9
    p = OnTimeParams(max_dipole_am2=2.0 / 0.9)
    cmd = dipole_to_on_times((2.0, 0.0, 0.0), p)
    assert cmd.saturated and cmd.counts == (80, 0, 0)
    assert cmd.scale == pytest.approx(80 / 90)
    assert cmd.effective_dipole_am2[0] == pytest.approx(2.0 * 80 / 90)
    # with the default 2 A m^2 coil, 1.8 A m^2 asks for 90 counts and gets 80, i.e. 1.6 A m^2
    cmd = dipole_to_on_times((1.8, 0.0, 0.0), P)
    assert cmd.counts == (80, 0, 0) and cmd.effective_dipole_am2[0] == pytest.approx(1.6)


@pytest.mark.parametrize("x, n", [(0.5, 1), (-0.5, -1), (1.5, 2), (2.5, 3), (-2.5, -3),
                                  (0.49999999999999994, 0), (-0.49999999999999994, 0), (79.5, 80), (0.0, 0)])
def test_round_half_away_from_zero(x, n):
    assert round_half_away(x) == n


def test_rounding_edges_end_to_end():
    # 2 A m^2 coil: 0.02 A m^2 per count; 0.01 is exactly half a count
    assert dipole_to_on_times((0.01, -0.01, 0.0099), P).counts == (1, -1, 0)
    assert dipole_to_on_times((0.03, -0.05, 0.0301), P).counts == (2, -3, 2)
    assert dipole_to_on_times((1.6, -1.6, 0.0), P).counts == (80, -80, 0)


def test_saturation_scales_the_whole_vector():
    cmd = dipole_to_on_times((3.2, 1.6, -0.8), P)      # asks for (160, 80, -40) counts
    assert cmd.saturated and cmd.scale == pytest.approx(0.5)
    assert cmd.counts == (80, 40, -20)                   # not (80, 80, -40): the direction is kept


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-50.0, 50.0, allow_nan=False), min_size=3, max_size=3))
def test_saturation_keeps_the_direction(m):
    m = np.array(m)
    cmd = dipole_to_on_times(m, P)
    n = np.array(cmd.counts)
    assert np.all(np.abs(n) <= 80)
    assert all(isinstance(c, int) for c in cmd.counts)
    ideal = m / P.max_dipole_am2 * 100 * cmd.scale       # the scaled command before rounding, counts
    assert np.all(np.abs(n - ideal) <= 0.5 + 1e-9)       # rounding is the only distortion
    if np.max(np.abs(m)) / P.max_dipole_am2 * 100 > 80:
        assert cmd.saturated and np.max(np.abs(n)) == 80
        # the applied dipole is parallel to the command within the rounding bound asin(sqrt(3)/2/80)
        cosang = n @ m / (np.linalg.norm(n) * np.linalg.norm(m))
        assert math.degrees(math.acos(min(1.0, cosang))) <= math.degrees(math.asin(math.sqrt(3) / 2 / 80)) + 1e-9
    else:
        assert not cmd.saturated and cmd.scale == 1.0
    assert np.allclose(cmd.effective_dipole_am2, effective_dipole(cmd.counts, P))


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.inf, 0), (0, 0, -math.inf), (1, 2), "abc"])
def test_non_finite_commands_raise(bad):
    with pytest.raises(ValueError, match="dipole_sbc_am2"):
        dipole_to_on_times(bad, P)


def test_magnetometer_window():
    assert not in_clean_window(0.0) and not in_clean_window(0.79)
    assert in_clean_window(0.8) and in_clean_window(0.9) and in_clean_window(0.999)
    with pytest.raises(ValueError, match="t_offset_s"):
        in_clean_window(1.0)
    with pytest.raises(ValueError, match="t_offset_s"):
        in_clean_window(-0.01)
    # whatever the command, no coil is on in the window
    for t in np.arange(0.8, 1.0, 0.005):
        assert coils_on(float(t), (80, -80, 80)) == (False, False, False)
    assert coils_on(0.0, (1, 0, -80)) == (True, False, True)
    assert coils_on(0.01, (1, 0, -80)) == (False, False, True)
    assert coils_on(0.795, (1, 0, -80)) == (False, False, True)


def test_bad_parameters_name_the_field():
    with pytest.raises(ValueError, match="max_dipole_am2"):
        OnTimeParams(max_dipole_am2=math.nan)
    with pytest.raises(ValueError, match="period_s"):
        OnTimeParams(period_s=1.005)
    with pytest.raises(ValueError, match="max_on_fraction"):
        OnTimeParams(max_on_fraction=1.0)
    with pytest.raises(ValueError, match="max_on_fraction"):
        OnTimeParams(period_s=2.0)                       # 160 counts: beyond the MTQ_CMD range
    with pytest.raises(ValueError, match="counts"):
        effective_dipole((101, 0, 0))
    with pytest.raises(ValueError, match="counts"):
        effective_dipole((1.5, 0, 0))


def test_effective_dipole_is_what_the_plant_torquer_applies(catalogue):
    from plant.devices.torquer import TorquerNode, TorquerParams
    node = TorquerNode(catalogue, TorquerParams(max_dipole_am2=P.max_dipole_am2))
    cmd = dipole_to_on_times((0.37, -1.21, 5.0), P)
    node._on_command((*cmd.counts, 0))
    node.on_sync(0, lambda frame: None)
    mean = node.mean_dipole_sbc_am2(0, 200)             # the whole 1 s period of 5 ms ticks
    assert mean == pytest.approx(cmd.effective_dipole_am2, abs=1e-12)
    # and the plant's coils are off in the clean window
    assert not np.any([node.dipole_sbc_am2(k) for k in range(160, 200)])
