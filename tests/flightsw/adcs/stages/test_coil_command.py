"""The coil command owner: the dipole as on-times, a dipole it cannot schedule as coils off, TORQUER_TEST."""
import numpy as np

from flightsw.adcs.stages.coil_command import CoilCommandOwner
from flightsw.mtq.on_time import OnTimeParams, dipole_to_on_times, effective_dipole

P = OnTimeParams(max_dipole_am2=2.0)


def test_the_dipole_goes_out_as_on_times_and_its_effective_dipole_is_kept(recorder):
    owner = CoilCommandOwner(recorder, P)
    on = owner.send(np.array([0.5, -1.0, 0.25]), "NOMINAL")
    assert recorder.commands == [tuple(dipole_to_on_times(np.array([0.5, -1.0, 0.25]), P).counts)]
    assert np.array_equal(owner.dipole_eff, on.effective_dipole_am2) and on.counts[1] < 0 < on.counts[0]


def test_a_dipole_that_cannot_be_scheduled_sends_the_coils_off(recorder):
    owner = CoilCommandOwner(recorder, P)
    owner.send(np.array([np.nan, 0.0, 0.0]), "SAFE")
    assert recorder.commands == [(0, 0, 0)] and not owner.dipole_eff.any()


def test_a_torquer_test_replaces_one_period_in_safe_only(recorder):
    owner = CoilCommandOwner(recorder, P)
    owner.request_test((40, 0, 0))
    owner.send(np.zeros(3), "NOMINAL")                  # not SAFE: kept for SAFE
    owner.send(np.zeros(3), "SAFE")
    owner.send(np.zeros(3), "SAFE")                     # one period only
    assert recorder.commands == [(0, 0, 0), (40, 0, 0), (0, 0, 0)]


def test_the_test_counts_effective_dipole_is_what_the_estimator_is_told(recorder):
    owner = CoilCommandOwner(recorder, P)
    owner.request_test((0, -20, 0))
    owner.send(np.zeros(3), "SAFE")
    assert np.array_equal(owner.dipole_eff, effective_dipole((0, -20, 0), P))
