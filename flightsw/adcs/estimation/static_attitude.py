"""Static (single-frame) attitude determination from vector pairs: TRIAD and Davenport's q-method.

Convention (flightsw/adcs/quaternion.py): scalar-last ``q_bi``; ``A(q_bi)`` maps inertial (reference)
components to body components, so a perfect measurement is ``b_i = A r_i``.  Attitude errors are the
small body-frame rotation vector ``dtheta`` with ``A_true = (I - [dtheta x]) A_est`` to first order;
covariances returned here are of that vector, rad^2.

TRIAD (Black 1964; Shuster & Oh 1981, "Three-axis attitude determination from vector observations",
J. Guidance Control 4(1)).  From two pairs, the more accurate one first, build orthonormal triads::

    t1 = v1,  t2 = (v1 x v2) / |v1 x v2|,  t3 = t1 x t2      (for body b and reference r)
    A  = [t1_b t2_b t3_b] [t1_r t2_r t3_r]^T

so ``A r1 = b1`` exactly: the first vector is trusted fully, the second only for the rotation about it.
Its error covariance, to first order in the (tangential) vector noises ``sigma1``, ``sigma2``
(Shuster & Oh 1981; Markley & Crassidis 2014, Ch. 5)::

    P = sigma1^2 I + |b1 x b2|^-2 [ (sigma2^2 - sigma1^2) b1 b1^T + sigma1^2 (b1.b2)(b1 b2^T + b2 b1^T) ]

Davenport's q-method (Davenport 1968, NASA TN D-4696; Markley & Crassidis 2014, Ch. 5) solves
Wahba's problem, minimise ``L(A) = 1/2 sum_i a_i |b_i - A r_i|^2``, for any number >= 2 of pairs.  With
``B = sum_i a_i b_i r_i^T``, ``S = B + B^T``, ``z = sum_i a_i b_i x r_i`` and scalar-last ordering::

    K = [[S - tr(B) I, z], [z^T, tr(B)]]        (4x4, symmetric)

the optimal quaternion is the unit eigenvector of ``K`` for its largest eigenvalue ``lambda_max``
(the gain ``tr(A B^T)`` at the optimum), and the loss is ``L = lambda_0 - lambda_max`` with
``lambda_0 = sum_i a_i``.  Weights are ``a_i = 1 / sigma_i^2``
(Shuster's QUEST measurement model: the measured unit vector has a tangential error of ``sigma_i``
rad per axis, Shuster & Oh 1981).  The attitude covariance is the inverse Fisher information
(Shuster 1989, "Maximum likelihood estimation of spacecraft attitude", J. Astronaut. Sci. 37(1))::

    P = [ sum_i sigma_i^-2 (I - b_i b_i^T) ]^-1

QUEST (Shuster & Oh 1981) finds the same eigenvector by Newton iteration on the characteristic
polynomial to save the eigen-decomposition.  With numpy on the OBC the symmetric 4x4 ``eigh`` is
cheap (the whole call with 5 vectors, validation included, measured about 0.19 ms on this machine)
and has no 180 deg singularity to work around, so only the q-method is carried.  Numerical note:
weights spanning more than about 1e8 cost eigenvector accuracy (about ``eps * a_max / a_min``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat

#: Smallest angle between two observed directions accepted as non-degenerate [chosen].  At 1 deg the
#: TRIAD / q-method error about the axis normal to both grows by ``1 / sin(1 deg) = 57`` times the
#: vector noise: still a valid (if poor) solution, its covariance says so.  Callers that need a usable
#: attitude should demand more (e.g. 10 deg) through the argument.
MIN_SEPARATION_RAD: float = math.radians(1.0)


@dataclass(frozen=True)
class AttitudeSolution:
    """A static attitude solution.

    ``q_bi``: scalar-last quaternion, inertial to body.  ``covariance_rad2``: 3x3 covariance of the
    body-frame small rotation error vector, rad^2.  ``loss``: Wahba loss ``lambda_0 - lambda_max``
    with the weights ``1/sigma^2`` (dimensionless; about half a chi-square with ``2 n - 3`` degrees of
    freedom for ``n`` consistent vectors).
    """

    q_bi: np.ndarray
    covariance_rad2: np.ndarray
    loss: float

    @property
    def sigma_rad(self) -> float:
        """RSS attitude uncertainty ``sqrt(trace P)``, rad."""
        return float(math.sqrt(max(float(np.trace(self.covariance_rad2)), 0.0)))


def _unit(name: str, v: Sequence[float]) -> np.ndarray:
    """``v / |v|`` as a float array of shape (3,); ValueError naming ``name`` if not usable."""
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 3-vector of numbers, got {v!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector, got shape {np.shape(v)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    n = float(np.linalg.norm(a))
    if not n > 1e-300:
        raise ValueError(f"{name} must be non-zero, got {a.tolist()}")
    return a / n


def _sigma(name: str, s: float) -> float:
    try:
        s = float(s)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {s!r}") from None
    if not (math.isfinite(s) and s > 0.0):
        raise ValueError(f"{name} must be a positive finite number (rad), got {s!r}")
    return s


def _check_separation(name: str, u: np.ndarray, v: np.ndarray, min_separation_rad: float) -> float:
    """|u x v| for unit vectors; ValueError if they are too close to parallel or antiparallel."""
    s = float(np.linalg.norm(np.cross(u, v)))
    if s < math.sin(min_separation_rad):
        ang = math.degrees(math.atan2(s, float(u @ v)))
        raise ValueError(f"{name}: vectors are (anti)parallel, {ang:.4g} deg apart "
                         f"(need at least {math.degrees(min_separation_rad):.4g} deg from 0 or 180)")
    return s


def _triad_frame(v1: np.ndarray, v2: np.ndarray, s: float) -> np.ndarray:
    t2 = np.cross(v1, v2) / s
    return np.column_stack((v1, t2, np.cross(v1, t2)))


def triad(b1_sbc: Sequence[float], r1_ref: Sequence[float], b2_sbc: Sequence[float],
          r2_ref: Sequence[float], *, min_separation_rad: float = MIN_SEPARATION_RAD) -> np.ndarray:
    """TRIAD attitude ``q_bi`` from two pairs (body measurement, inertial reference), best pair first.

    The first pair is matched exactly (``A r1 = b1``).  Vectors need not be unit length.  Raises
    ValueError for non-finite or zero vectors, or for body or reference pairs closer than
    ``min_separation_rad`` to parallel or antiparallel.
    """
    b1, r1 = _unit("b1_sbc", b1_sbc), _unit("r1_ref", r1_ref)
    b2, r2 = _unit("b2_sbc", b2_sbc), _unit("r2_ref", r2_ref)
    sb = _check_separation("triad body vectors", b1, b2, min_separation_rad)
    sr = _check_separation("triad reference vectors", r1, r2, min_separation_rad)
    a = _triad_frame(b1, b2, sb) @ _triad_frame(r1, r2, sr).T
    return quat.from_dcm(a)


def triad_covariance(b1_sbc: Sequence[float], b2_sbc: Sequence[float], sigma1_rad: float,
                     sigma2_rad: float, *, min_separation_rad: float = MIN_SEPARATION_RAD) -> np.ndarray:
    """Shuster & Oh (1981) first-order covariance (rad^2, body frame) of the TRIAD attitude error.

    ``sigma1_rad``, ``sigma2_rad``: tangential noise per axis of the first and second unit vectors.
    """
    b1, b2 = _unit("b1_sbc", b1_sbc), _unit("b2_sbc", b2_sbc)
    s1, s2 = _sigma("sigma1_rad", sigma1_rad), _sigma("sigma2_rad", sigma2_rad)
    s = _check_separation("triad body vectors", b1, b2, min_separation_rad)
    c = float(b1 @ b2)
    return (s1 * s1 * np.eye(3)
            + ((s2 * s2 - s1 * s1) * np.outer(b1, b1)
               + s1 * s1 * c * (np.outer(b1, b2) + np.outer(b2, b1))) / (s * s))


def q_method(body_vectors: Sequence[Sequence[float]], reference_vectors: Sequence[Sequence[float]],
             sigmas_rad: Sequence[float], *,
             min_separation_rad: float = MIN_SEPARATION_RAD) -> AttitudeSolution:
    """Weighted least-squares attitude (Davenport q-method) from ``n >= 2`` vector pairs.

    ``body_vectors[i]`` (measured, body frame) pairs with ``reference_vectors[i]`` (inertial);
    ``sigmas_rad[i]`` is its tangential noise per axis (rad); weights are ``1/sigma^2``.
    Raises ValueError for fewer than two pairs, mismatched lengths, non-finite or zero vectors,
    non-positive sigmas, or when no two body (or reference) vectors are at least
    ``min_separation_rad`` from parallel (the attitude is then not determined about that axis).
    """
    n = len(body_vectors)
    if n < 2:
        raise ValueError(f"q_method needs at least 2 vector pairs, got {n}")
    if len(reference_vectors) != n or len(sigmas_rad) != n:
        raise ValueError(f"q_method: {n} body vectors but {len(reference_vectors)} reference vectors "
                         f"and {len(sigmas_rad)} sigmas")
    bs = np.array([_unit(f"body_vectors[{i}]", v) for i, v in enumerate(body_vectors)])
    rs = np.array([_unit(f"reference_vectors[{i}]", v) for i, v in enumerate(reference_vectors)])
    w = np.array([1.0 / _sigma(f"sigmas_rad[{i}]", s) ** 2 for i, s in enumerate(sigmas_rad)])
    for label, vs in (("body", bs), ("reference", rs)):
        cross = np.linalg.norm(np.cross(vs[:, None, :], vs[None, :, :]), axis=2)
        if float(cross.max()) < math.sin(min_separation_rad):
            raise ValueError(f"q_method {label} vectors are all (anti)parallel to within "
                             f"{math.degrees(min_separation_rad):.4g} deg: attitude undetermined")
    b_mat = (bs * w[:, None]).T @ rs                    # B = sum a_i b_i r_i^T
    z = (np.cross(bs, rs) * w[:, None]).sum(axis=0)     # z = sum a_i b_i x r_i
    tr = float(np.trace(b_mat))
    k = np.empty((4, 4))
    k[:3, :3] = b_mat + b_mat.T - tr * np.eye(3)
    k[:3, 3] = z
    k[3, :3] = z
    k[3, 3] = tr
    evals, evecs = np.linalg.eigh(k)
    q = quat.normalise(evecs[:, 3])
    loss = float(w.sum() - evals[3])
    info = (w.sum() * np.eye(3) - (bs * w[:, None]).T @ bs)   # sum a_i (I - b_i b_i^T)
    cov = np.linalg.inv(info)
    return AttitudeSolution(q_bi=q, covariance_rad2=0.5 * (cov + cov.T), loss=max(loss, 0.0))
