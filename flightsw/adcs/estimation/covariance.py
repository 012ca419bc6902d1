"""The covariance's arithmetic in the estimator (flightsw/adcs/estimation/ekf.py): the
third-order transition matrix ``Phi`` of ``F``, and the symmetrising and eigenvalue floor that keep
``P`` positive definite after every propagate and update."""
from __future__ import annotations

import numpy as np

_EYE: dict[int, np.ndarray] = {}
_EPS = float(np.finfo(float).eps)


def _eye(n: int) -> np.ndarray:
    """The n x n identity, made once (read only)."""
    if n not in _EYE:
        e = np.eye(n)
        e.flags.writeable = False
        _EYE[n] = e
    return _EYE[n]


def transition_matrix(f: np.ndarray, dt: float) -> np.ndarray:
    """``Phi = I + F dt + (F dt)^2/2 + (F dt)^3/6`` (the size of F)."""
    a = f * dt
    a2 = a @ a
    return _eye(len(f)) + a + 0.5 * a2 + (a2 @ a) / 6.0



def condition(pm: np.ndarray, floor: float) -> tuple[np.ndarray, bool]:
    """``pm`` symmetrised, its eigenvalues floored at ``floor`` (positive definite), and whether a
    floor was applied.  A non-finite ``pm`` is returned as it is (the filter's health reports it;
    never hidden)."""
    pm = 0.5 * (pm + pm.T)
    if not np.all(np.isfinite(pm)):
        return pm, False
    if clearly_above_floor(pm, floor):
        return pm, False
    evals, evecs = np.linalg.eigh(pm)
    if evals[0] < floor:
        pm = (evecs * np.maximum(evals, floor)) @ evecs.T
        return 0.5 * (pm + pm.T), True
    return pm, False


def clearly_above_floor(pm: np.ndarray, floor: float) -> bool:
    """True when the smallest eigenvalue of ``pm`` is surely above ``floor``: the Cholesky factor
    of ``pm - c I`` exists with ``c = floor + 2 n (n + 1) eps trace(pm)``, which exceeds the
    backward errors of the factorisation and of ``eigh`` (both ``O(n eps |P|)``, Golub & Van
    Loan 2013, Secs. 4.2.6 and 8.4), so ``eigh`` would find nothing to repair either.  About
    10x cheaper than ``eigh``; when False, ``eigh`` decides."""
    n = len(pm)
    c = floor + 2.0 * n * (n + 1) * _EPS * float(np.trace(pm))
    try:
        np.linalg.cholesky(pm - c * _eye(n))
    except np.linalg.LinAlgError:
        return False
    return True
