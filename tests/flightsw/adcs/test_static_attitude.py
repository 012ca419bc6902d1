"""TRIAD and Davenport q-method against simulated truth.

Truth attitudes and their matrices come from the plant's independent quaternion code
(plant/dynamics.py); measured unit vectors get tangential Gaussian noise of ``sigma`` rad per axis
(Shuster's measurement model).  Monte Carlo statistics check the covariance formulas and the
weighting, so each test can fail if the algebra (or its sign conventions) is wrong.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flightsw.adcs.estimation import AttitudeSolution, q_method, triad, triad_covariance
from plant.quaternion import quat_conjugate, quat_from_axis_angle, quat_multiply, quat_to_dcm

DEG = math.pi / 180.0


def random_q(rng: np.random.Generator, angle: float | None = None) -> tuple[float, ...]:
    axis = rng.standard_normal(3)
    return quat_from_axis_angle(axis, rng.uniform(0.0, math.pi) if angle is None else angle)


def dcm(q) -> np.ndarray:
    return np.array(quat_to_dcm(tuple(float(x) for x in q)))


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def noisy(b: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Unit vector with a tangential error of ``sigma`` rad per axis."""
    n = rng.standard_normal(3) * sigma
    return unit(b + n - (n @ b) * b)


def error_vector(q_true, q_est) -> np.ndarray:
    """Body-frame rotation vector from the estimate to the truth (plant quaternion code)."""
    dq = quat_multiply(tuple(q_true), quat_conjugate(tuple(float(x) for x in q_est)))
    v, w = np.array(dq[:3]), dq[3]
    s = np.linalg.norm(v)
    if s == 0.0:
        return np.zeros(3)
    ang = 2.0 * math.atan2(s, abs(w))
    return v / s * ang * (1.0 if w >= 0 else -1.0)


def angle_between(q_true, q_est) -> float:
    """Rotation angle of A_est^T A_true (rad), from the DCMs."""
    m = dcm(q_est).T @ dcm(q_true)
    s = 0.5 * np.linalg.norm([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    return math.atan2(s, (np.trace(m) - 1.0) / 2.0)


# ----------------------------------------------------------------------------- TRIAD

def test_triad_exact_on_noise_free_vectors_including_180_deg():
    rng = np.random.default_rng(11)
    attitudes = [random_q(rng) for _ in range(60)] + [random_q(rng, math.pi) for _ in range(5)] \
        + [(0.0, 0.0, 0.0, 1.0)]
    for q in attitudes:
        a = dcm(q)
        r1, r2 = unit(rng.standard_normal(3)), unit(rng.standard_normal(3))
        scale1, scale2 = rng.uniform(0.1, 50.0, size=2)          # need not be unit length
        q_est = triad(scale1 * a @ r1, r1, a @ r2, scale2 * r2)
        assert angle_between(q, q_est) < 1e-9
        assert abs(np.linalg.norm(q_est) - 1.0) < 1e-12


def test_triad_trusts_the_first_vector_fully():
    rng = np.random.default_rng(12)
    for _ in range(20):
        a = dcm(random_q(rng))
        r1, r2 = unit(rng.standard_normal(3)), unit(rng.standard_normal(3))
        b1, b2 = noisy(a @ r1, 1 * DEG, rng), noisy(a @ r2, 5 * DEG, rng)
        a_est = dcm(triad(b1, r1, b2, r2))
        np.testing.assert_allclose(a_est @ r1, b1, atol=1e-12)


def test_triad_covariance_matches_monte_carlo_and_order_matters():
    """Shuster & Oh covariance vs 3000 trials: magnetometer-like 1 deg first, CSS-like 3 deg second,
    60 deg apart.  Putting the worse vector first must give a larger error (Black's rule)."""
    rng = np.random.default_rng(13)
    q = random_q(rng)
    a = dcm(q)
    r1 = unit(rng.standard_normal(3))
    r2 = unit(np.cos(60 * DEG) * r1 + np.sin(60 * DEG) * unit(np.cross(r1, rng.standard_normal(3))))
    s1, s2 = 1 * DEG, 3 * DEG
    b1, b2 = a @ r1, a @ r2
    n = 3000
    good, bad = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        m1, m2 = noisy(b1, s1, rng), noisy(b2, s2, rng)
        good[i] = error_vector(q, triad(m1, r1, m2, r2))
        bad[i] = error_vector(q, triad(m2, r2, m1, r1))
    p_mc = good.T @ good / n
    p_th = triad_covariance(b1, b2, s1, s2)
    assert np.linalg.norm(p_mc - p_th) / np.linalg.norm(p_th) < 0.08
    assert np.abs(good.mean(axis=0)).max() < 4 * math.sqrt(np.trace(p_th) / n)
    p_bad = triad_covariance(b2, b1, s2, s1)                  # traces 22.3 vs 14.3 deg^2
    assert np.linalg.norm(bad.T @ bad / n - p_bad) / np.linalg.norm(p_bad) < 0.08
    assert np.mean(np.sum(bad ** 2, axis=1)) > 1.3 * np.mean(np.sum(good ** 2, axis=1))


@pytest.mark.parametrize("b1,b2", [
    ([1, 0, 0], [2, 0, 0]),                                   # parallel
    ([0, 0, 1], [0, 0, -3]),                                  # antiparallel
    ([1, 0, 0], [1, 1e-3, 0]),                                # 0.06 deg apart
])
def test_triad_rejects_degenerate_body_pairs(b1, b2):
    with pytest.raises(ValueError, match="parallel"):
        triad(b1, [1, 0, 0], b2, [0, 1, 0])
    with pytest.raises(ValueError, match="parallel"):
        triad([1, 0, 0], b1, [0, 1, 0], b2)                   # as reference pair


@pytest.mark.parametrize("bad", [[math.nan, 0, 1], [0, math.inf, 0], [0, 0, 0], [1, 2], "abc"])
def test_triad_rejects_bad_vectors(bad):
    with pytest.raises(ValueError):
        triad(bad, [1, 0, 0], [0, 1, 0], [0, 1, 0])
    with pytest.raises(ValueError):
        triad([1, 0, 0], [1, 0, 0], [0, 1, 0], bad)


def test_triad_near_degenerate_but_valid_is_still_exact():
    rng = np.random.default_rng(14)
    q = random_q(rng)
    a = dcm(q)
    r1 = unit(rng.standard_normal(3))
    r2 = unit(r1 + 0.035 * unit(np.cross(r1, rng.standard_normal(3))))     # about 2 deg apart
    assert angle_between(q, triad(a @ r1, r1, a @ r2, r2)) < 1e-8
    with pytest.raises(ValueError):
        triad(a @ r1, r1, a @ r2, r2, min_separation_rad=5 * DEG)
    with pytest.raises(ValueError, match="sigma"):
        triad_covariance(a @ r1, a @ r2, 0.0, 1e-3)


# ----------------------------------------------------------------------------- q-method

@pytest.mark.parametrize("n", [2, 3, 6])
def test_q_method_exact_on_noise_free_vectors(n):
    rng = np.random.default_rng(20 + n)
    for k in range(30):
        q = random_q(rng, math.pi if k == 0 else None)
        a = dcm(q)
        refs = [unit(rng.standard_normal(3)) for _ in range(n)]
        sol = q_method([a @ r for r in refs], refs, rng.uniform(1e-4, 0.1, size=n))
        assert isinstance(sol, AttitudeSolution)
        assert angle_between(q, sol.q_bi) < 1e-9
        assert sol.loss < 1e-6


def test_q_method_weights_covariance_and_loss_against_monte_carlo():
    """Three vectors of 0.1, 1 and 5 deg: the 1/sigma^2 weighting must beat equal weights, the
    covariance must match the Monte Carlo one, and 2 * loss must average 2n - 3 = 3 dof."""
    rng = np.random.default_rng(30)
    q = random_q(rng)
    a = dcm(q)
    refs = [unit(rng.standard_normal(3)) for _ in range(3)]
    sig = np.array([0.1, 1.0, 5.0]) * DEG
    n = 3000
    err_w, err_eq, two_loss = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    for i in range(n):
        meas = [noisy(a @ r, s, rng) for r, s in zip(refs, sig)]
        sol = q_method(meas, refs, sig)
        err_w[i] = error_vector(q, sol.q_bi)
        two_loss[i] = 2.0 * sol.loss
        err_eq[i] = error_vector(q, q_method(meas, refs, [1 * DEG] * 3).q_bi)
    p_th = q_method([a @ r for r in refs], refs, sig).covariance_rad2
    p_mc = err_w.T @ err_w / n
    assert np.linalg.norm(p_mc - p_th) / np.linalg.norm(p_th) < 0.08
    mse_w, mse_eq = np.mean(np.sum(err_w ** 2, 1)), np.mean(np.sum(err_eq ** 2, 1))
    assert mse_w < 0.5 * mse_eq
    assert abs(two_loss.mean() - 3.0) < 0.2                   # chi2(3): sd of the mean 0.045


def test_q_method_two_vectors_tends_to_triad_when_first_is_much_better():
    rng = np.random.default_rng(31)
    a = dcm(random_q(rng))
    r1, r2 = unit(rng.standard_normal(3)), unit(rng.standard_normal(3))
    b1, b2 = noisy(a @ r1, 1 * DEG, rng), noisy(a @ r2, 1 * DEG, rng)
    q_t = triad(b1, r1, b2, r2)
    q_q = q_method([b1, b2], [r1, r2], [1e-4, 1e-1]).q_bi
    assert angle_between(q_t, q_q) < 1e-7


@pytest.mark.parametrize("body,refs,sigmas,match", [
    ([[1, 0, 0]], [[1, 0, 0]], [0.01], "at least 2"),
    ([[1, 0, 0], [0, 1, 0]], [[1, 0, 0]], [0.01, 0.01], "reference"),
    ([[1, 0, 0], [2, 0, 0], [-1, 0, 0]], [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.01] * 3, "parallel"),
    ([[1, 0, 0], [0, 1, 0]], [[0, 0, 1], [0, 0, 2]], [0.01] * 2, "parallel"),
    ([[1, 0, 0], [0, math.nan, 1]], [[1, 0, 0], [0, 1, 0]], [0.01] * 2, "finite"),
    ([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 0, 0]], [0.01] * 2, "non-zero"),
    ([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 1, 0]], [0.01, 0.0], "sigma"),
    ([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 1, 0]], [0.01, math.nan], "sigma"),
])
def test_q_method_rejects_bad_input(body, refs, sigmas, match):
    with pytest.raises(ValueError, match=match):
        q_method(body, refs, sigmas)
