"""The EKF's fast paths against its general numpy ones, over random inputs: the diagonal-inertia
error-dynamics matrix and inertia forms must be the same bits, the Cholesky test must never skip a
repair the eigen-decomposition would make."""
import numpy as np
from hypothesis import given, strategies as st

from flightsw.adcs.estimation.covariance import clearly_above_floor, transition_matrix
from flightsw.adcs.estimation.ekf import Ekf
from flightsw.adcs.estimation.ekf_params import EkfParams
from flightsw.adcs.estimation.error_dynamics import error_dynamics_diagonal, error_dynamics_matrix
from flightsw.adcs.estimation.rigid_body_model import inertia_forms

comp = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(comp, comp, comp)
moment = st.floats(0.05, 2.0)
moments = st.tuples(moment, moment, moment)


@given(moments)
def test_diagonal_inertia_forms_are_lapacks(d):
    j = np.diag(d)
    c = inertia_forms(j, "inertia")
    assert c.jmin == float(np.linalg.eigvalsh(j)[0])
    assert np.array_equal(c.jinv, np.linalg.inv(j))
    assert c.kf == tuple(np.linalg.inv(j).ravel().tolist())
    assert c.diag == (tuple(d), tuple(np.diag(np.linalg.inv(j)).tolist()))


@given(moments, vec, vec, vec, vec, vec, st.booleans(), st.booleans(), st.booleans())
def test_diagonal_error_dynamics_is_the_general_matrix_bit_for_bit(d, w, hw, field, torque, err,
                                                                  torque_states, dipole, inertia):
    w, hw = np.array(w) * 0.05, np.array(hw) * 0.02
    field, torque = np.array(field) * 5e-5, np.array(torque) * 1e-5
    model = np.array(d)
    j = np.diag(model * (1.0 + 0.3 * np.array(err)))           # J_e, the flown inertia
    c = inertia_forms(j, "inertia")
    f_field = field if dipole else None
    f_moments = model if inertia else None
    n = 6 + 3 * (torque_states + dipole + inertia)
    want = error_dynamics_matrix(w, c.j, hw, c.jinv, torque_states, f_field, f_moments, torque)
    got = error_dynamics_diagonal(tuple(w.tolist()), c.diag[0], c.diag[1], tuple(hw.tolist()), n, torque_states,
                                  None if f_field is None else tuple(field.tolist()),
                                  None if f_moments is None else tuple(model.tolist()), tuple(torque.tolist()))
    assert got.shape == want.shape
    assert np.array_equal(got, want)
    assert np.array_equal(transition_matrix(got, 0.1), transition_matrix(want, 0.1))


def random_covariance(rng, n, smallest):
    """A symmetric matrix with eigenvalues from ``smallest`` up to 1e-2, random eigenvectors."""
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    ev = np.geomspace(smallest, 1e-2, n) if smallest > 0 else np.r_[smallest, np.geomspace(1e-12, 1e-2, n - 1)]
    p = (q * ev) @ q.T
    return 0.5 * (p + p.T)


@given(st.integers(0, 2 ** 32 - 1), st.sampled_from([6, 9, 15]),
       st.sampled_from([-1e-12, -1e-17, 0.0, 1e-19, 1e-18, 2e-18, 1e-16, 1e-12, 1e-6]))
def test_the_cholesky_test_never_skips_a_repair(seed, n, smallest):
    p = random_covariance(np.random.default_rng(seed), n, smallest)
    floor = EkfParams().covariance_eigen_floor
    if clearly_above_floor(p, floor):
        assert float(np.linalg.eigh(p)[0][0]) >= floor


def test_the_cholesky_test_passes_a_well_conditioned_covariance():
    p = random_covariance(np.random.default_rng(7), 15, 1e-14)
    assert clearly_above_floor(p, EkfParams().covariance_eigen_floor)


def test_a_covariance_below_the_floor_is_still_repaired():
    ekf = Ekf(EkfParams())
    p = random_covariance(np.random.default_rng(3), 6, -1e-12)
    out = ekf._condition(p)
    assert ekf.covariance_repairs == 1
    ev = np.linalg.eigvalsh(out)                  # floored, to the rounding of the largest eigenvalue
    assert ev[0] >= EkfParams().covariance_eigen_floor - 10 * np.finfo(float).eps * ev[-1]
