"""The EKF's parts on their own (flightsw/adcs/estimation/): the optional blocks' layout, the process
noise against its formula, the NIS monitor's window and clip, and one pass of the iterated update
against the textbook Kalman update; the filter as a whole is tested in test_ekf.py."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.ekf_params import EkfParams
from flightsw.adcs.estimation.measurement_update import iterated_update, prior_nis
from flightsw.adcs.estimation.nis_monitor import NisMonitor
from flightsw.adcs.estimation.process_noise import CACHE_SIZE, ProcessNoise
from flightsw.adcs.estimation.state_layout import MAX_INERTIA_ERROR, StateLayout

ON = {"torque_random_walk_nm_sqrt_s": 2e-9, "dipole_random_walk_am2_sqrt_s": 1e-6,
      "inertia_random_walk_sqrt_s": 1e-6}


def params_with(torque: bool, dipole: bool, inertia: bool) -> EkfParams:
    keep = dict(zip(ON, (torque, dipole, inertia)))
    return EkfParams(**{name: density for name, density in ON.items() if keep[name]})


@pytest.mark.parametrize("blocks", list(itertools.product((False, True), repeat=3)))
def test_the_layout_puts_the_blocks_present_in_order(blocks):
    p = params_with(*blocks)
    lay = StateLayout.of(p)
    starts = [6 + 3 * sum(blocks[:k]) for k in range(3)]
    assert (lay.torque, lay.dipole, lay.inertia) == blocks
    assert lay.size == 6 + 3 * sum(blocks)
    assert [s for s, _ in lay.random_walks(p)] == [s for s, on in zip(starts, blocks) if on]
    assert [d for _, d in lay.random_walks(p)] == [d for d, on in zip(ON.values(), blocks) if on]
    if blocks[1]:
        assert lay.dipole_start == starts[1]
    if blocks[2]:
        assert lay.inertia_start == starts[2]


def test_the_layout_extends_a_6x6_covariance_with_the_initial_sigmas():
    p = params_with(True, True, True)
    lay = StateLayout.of(p)
    p6 = np.diag(np.arange(1.0, 7.0))
    full = lay.full_covariance(p6, p)
    want = [p.initial_sigma_torque_nm ** 2] * 3 + [p.initial_sigma_dipole_am2 ** 2] * 3 \
        + [p.initial_sigma_inertia ** 2] * 3
    assert full.shape == (15, 15)
    assert np.array_equal(full[:6, :6], p6) and not full[:6, 6:].any() and not full[6:, :6].any()
    assert np.array_equal(np.diag(full)[6:], want)
    assert lay.full_covariance(full, p) is full                    # a full-size one is left alone
    default = StateLayout.of(EkfParams()).full_covariance(None, EkfParams())
    assert np.allclose(np.sqrt(np.diag(default)), [math.radians(20.0)] * 3 + [math.radians(1.0)] * 3)


def test_a_correction_lands_in_the_blocks_present_and_clamps_the_inertia_errors():
    zero = np.zeros(3)
    dx = np.arange(15.0)
    lay = StateLayout.of(params_with(False, True, True))            # 12 states: dipole 6-8, inertia 9-11
    b, m, e = lay.corrected(zero, zero, zero, dx[:12])
    assert not b.any()
    assert np.array_equal(m, dx[6:9])
    assert np.array_equal(e, [MAX_INERTIA_ERROR] * 3)              # 9, 10, 11 clamped
    _, _, e = lay.corrected(zero, zero, np.full(3, -0.2), -0.1 * np.ones(12))
    assert np.allclose(e, -0.3)


def test_process_noise_is_the_white_noise_acceleration_model_and_rescheduled():
    p = params_with(True, False, True)                              # 12 states: torque 6-8, inertia 9-11
    noise = ProcessNoise(p, StateLayout.of(p))
    h = 0.25
    sa2, sw2 = p.attitude_noise_rad_sqrt_s ** 2, p.rate_random_walk_rad_s_sqrt_s ** 2
    per_axis = np.array([[sa2 * h + sw2 * h ** 3 / 3.0, sw2 * h * h / 2.0], [sw2 * h * h / 2.0, sw2 * h]])
    q = noise.over(h)
    assert np.allclose(q[:6, :6], np.kron(per_axis, np.eye(3)), rtol=1e-15, atol=0.0)
    assert np.allclose(np.diag(q)[6:], [p.torque_random_walk_nm_sqrt_s ** 2 * h] * 3
                       + [p.inertia_random_walk_sqrt_s ** 2 * h] * 3, rtol=1e-15, atol=0.0)
    assert np.count_nonzero(q) == 6 + 6 + 6                        # diagonal, cross terms, optional blocks
    assert not q.flags.writeable and noise.over(h) is q
    noise.set_rate_noise(1e-7)
    assert noise.over(h)[3, 3] == pytest.approx(1e-14 * h)
    for bad in (0.0, -1e-6, math.nan, math.inf):
        with pytest.raises(ValueError, match="rate_random_walk_rad_s_sqrt_s"):
            noise.set_rate_noise(bad)
    for k in range(3 * CACHE_SIZE):                                 # bounded: never more kept
        noise.over(0.01 * (k + 1))
        assert len(noise._cache) <= CACHE_SIZE


def test_the_nis_monitor_clips_at_the_gate_and_judges_a_full_enough_window():
    mon = NisMonitor(window=4, min_samples=3, mean_max=4.0, gate_chi2=10.0)
    assert math.isnan(mon.mean) and not mon.diverged
    mon.record(50.0)                                                # clipped to the gate
    mon.record(math.nan)                                            # counts as the gate
    assert mon.mean == 10.0 and not mon.diverged                   # 2 < min_samples
    mon.record(1.0)
    assert mon.mean == 7.0 and mon.diverged
    for _ in range(3):
        mon.record(1.0)                                             # the window drops the old values
    assert mon.mean == 1.0 and not mon.diverged
    mon.clear()
    assert math.isnan(mon.mean)
    ungated = NisMonitor(window=2, min_samples=1, mean_max=4.0, gate_chi2=math.inf)
    ungated.record(1e9)
    assert ungated.mean == 1e9


def test_one_pass_of_the_iterated_update_is_the_kalman_update():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(9, 9)) * 1e-2
    p0 = a @ a.T + 1e-6 * np.eye(9)
    q0 = quat.normalise(rng.normal(size=4))
    refs = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])
    dcm = quat.to_dcm(q0)
    meas = (refs @ dcm.T) + 1e-4 * rng.normal(size=(2, 3))
    meas /= np.linalg.norm(meas, axis=1)[:, None]
    r_var = np.array([1e-8, 4e-8])
    nis, y, hs = prior_nis(q0, p0[:3, :3], refs, meas, r_var)
    dx, pn, it = iterated_update(q0, p0, refs, meas, r_var, hs, y, threshold_rad=1.0, max_iterations=5)
    h = np.zeros((6, 9))
    h[:, :3] = hs.reshape(6, 3)
    r = np.diag(np.repeat(r_var, 3))
    s = h @ p0 @ h.T + r
    k = p0 @ h.T @ np.linalg.inv(s)
    assert it == 1
    assert np.allclose(dx, k @ y.reshape(-1), rtol=1e-9, atol=1e-15)
    ikh = np.eye(9) - k @ h
    assert np.allclose(pn, ikh @ p0 @ ikh.T + k @ r @ k.T, rtol=1e-9, atol=1e-18)      # Joseph form
    assert np.allclose(pn, ikh @ p0, rtol=0.0, atol=1e-10 * np.abs(p0).max())      # = (I - K H) P at this K
    assert np.allclose(nis, [y[i] @ np.linalg.solve(s[3 * i:3 * i + 3, 3 * i:3 * i + 3], y[i]) for i in range(2)])
