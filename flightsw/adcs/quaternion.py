"""Onboard attitude algebra (the flight software's own; it never imports the plant).

Same convention as the plant (plant/dynamics.py), so telemetry compares directly: scalar last,
q = [x, y, z, w] = [e sin(phi/2), cos(phi/2)], ``q_ba`` is frame b relative to frame a, its DCM
maps a-components to b-components, A(q) = (w^2 - |e|^2) I + 2 e e^T - 2 w [e x], and the
product is Shuster's, A(p (x) q) = A(p) A(q) (Markley & Crassidis 2014, Ch. 2).

Two forms of every operation:

* ``*_f`` (flight-code style): plain floats in (any sequence), tuples out, ``math`` functions, no
  numpy.  A numpy call costs about 1 us of interpreter overhead whatever its size, so at 3 and 4
  elements the float forms are 5-20x cheaper; the 10 Hz control stage and the reference use them.
* the numpy forms (``multiply``, ``to_dcm``, ...): the same arithmetic, returned as arrays, for the
  callers that go on with numpy.

Both do the very operations numpy did in this module's earlier numpy-only form, in the same order
(sums left to right, as numpy's 3- and 4-element dot and norm do), so they give the same bits; the
tests (tests/flightsw/adcs/test_float_algebra.py) compare them with numpy formulations.  One
product is left to numpy where bits matter: a full matrix times a vector (``mat_vec_blas``), which
OpenBLAS rounds with fused multiply-adds.  A DCM is a flat row-major 9-tuple (``a00, a01, ...``).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

Vec = Sequence[float]


def as_floats(x) -> Sequence[float]:
    """``x`` as a sequence of Python floats (an ndarray's elements unpack as slower numpy scalars)."""
    return x.tolist() if isinstance(x, np.ndarray) else x


# ------------------------------------------------------------------------------ float forms

def cross_f(a: Vec, b: Vec) -> tuple[float, float, float]:
    """a x b (the products and differences of ``np.cross``)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def dot_f(a: Vec, b: Vec) -> float:
    """a . b, summed left to right (numpy's order for three elements)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return a0 * b0 + a1 * b1 + a2 * b2


def norm_f(a: Vec) -> float:
    """|a| = sqrt(a . a) (``np.linalg.norm`` of a 3-vector)."""
    a0, a1, a2 = a
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


def multiply_f(p: Vec, q: Vec) -> tuple[float, float, float, float]:
    """p (x) q with A(p (x) q) = A(p) A(q): [pw qv + qw pv - pv x qv, pw qw - pv . qv]."""
    p0, p1, p2, pw = p
    q0, q1, q2, qw = q
    return (pw * q0 + qw * p0 - (p1 * q2 - p2 * q1),
            pw * q1 + qw * p1 - (p2 * q0 - p0 * q2),
            pw * q2 + qw * p2 - (p0 * q1 - p1 * q0),
            pw * qw - (p0 * q0 + p1 * q1 + p2 * q2))


def conjugate_f(q: Vec) -> tuple[float, float, float, float]:
    x, y, z, w = q
    return (-x, -y, -z, w)


def normalise_f(q: Vec) -> tuple[float, float, float, float]:
    """q / |q|, sign chosen with w >= 0."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return (x, y, z, w) if w >= 0 else (-x, -y, -z, -w)


def to_dcm_f(q: Vec) -> tuple[float, ...]:
    """A(q) = (w^2 - |e|^2) I + 2 e e^T - 2 w [e x], flat row-major."""
    x, y, z, w = q
    s = w * w - (x * x + y * y + z * z)
    w2 = 2.0 * w
    return (s + 2.0 * (x * x), 2.0 * (x * y) + w2 * z, 2.0 * (x * z) - w2 * y,
            2.0 * (y * x) - w2 * z, s + 2.0 * (y * y), 2.0 * (y * z) + w2 * x,
            2.0 * (z * x) + w2 * y, 2.0 * (z * y) - w2 * x, s + 2.0 * (z * z))


def mat_vec_f(a: Sequence[float], v: Vec) -> tuple[float, float, float]:
    """A v of a flat row-major 3x3 ``a``, each row summed left to right (numpy's bits when each row
    has one non-zero, as the flight's diagonal inertia; for a full matrix see ``mat_vec_blas``)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    v0, v1, v2 = v
    return (a00 * v0 + a01 * v1 + a02 * v2, a10 * v0 + a11 * v1 + a12 * v2, a20 * v0 + a21 * v1 + a22 * v2)


def mat_t_vec_f(a: Sequence[float], v: Vec) -> tuple[float, float, float]:
    """A^T v of a flat row-major 3x3 ``a``, summed left to right (numpy's order for ``a.T @ v``)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    v0, v1, v2 = v
    return (a00 * v0 + a10 * v1 + a20 * v2, a01 * v0 + a11 * v1 + a21 * v2, a02 * v0 + a12 * v1 + a22 * v2)


def mat_vec_blas(a: Sequence[float], v: Vec) -> list[float]:
    """A v of a flat row-major 3x3 ``a`` computed by numpy's matmul, i.e. OpenBLAS's gemv, which
    rounds with fused multiply-adds: plain floats (no ``math.fma`` before Python 3.13) cannot give
    its bits, so the flight's ``A v`` with a full matrix stays this one numpy product."""
    return (np.array(a).reshape(3, 3) @ np.array(v)).tolist()


def from_dcm_f(a: Sequence[float]) -> tuple[float, float, float, float]:
    """Quaternion of a flat row-major DCM (Shepperd's method: the largest of w, x, y, z first)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    tr = a00 + a11 + a22
    big = max(tr, a00, a11, a22)             # the first of equal ones, as np.argmax
    if tr == big:
        w = 0.5 * math.sqrt(1.0 + tr)
        f = 4 * w
        q = ((a12 - a21) / f, (a20 - a02) / f, (a01 - a10) / f, w)
    elif a00 == big:
        x = 0.5 * math.sqrt(1.0 + 2 * a00 - tr)
        f = 4 * x
        q = (x, (a01 + a10) / f, (a02 + a20) / f, (a12 - a21) / f)
    elif a11 == big:
        y = 0.5 * math.sqrt(1.0 + 2 * a11 - tr)
        f = 4 * y
        q = ((a01 + a10) / f, y, (a12 + a21) / f, (a20 - a02) / f)
    else:
        z = 0.5 * math.sqrt(1.0 + 2 * a22 - tr)
        f = 4 * z
        q = ((a02 + a20) / f, (a12 + a21) / f, z, (a01 - a10) / f)
    return normalise_f(q)


def from_axes_f(x: Vec, y: Vec, z: Vec) -> tuple[float, float, float, float]:
    """Quaternion of the frame whose axes are the unit vectors x, y, z (the rows of A)."""
    return from_dcm_f((*x, *y, *z))


def from_axis_angle_f(axis: Vec, angle_rad: float) -> tuple[float, float, float, float]:
    """[u sin(phi/2), cos(phi/2)] with u = axis / |axis|."""
    n = norm_f(axis)
    s = math.sin(angle_rad / 2)
    a0, a1, a2 = axis
    return ((a0 / n) * s, (a1 / n) * s, (a2 / n) * s, math.cos(angle_rad / 2))


def error_f(q_target: Vec, q: Vec) -> tuple[float, float, float, float]:
    """Error quaternion q_e = q (x) q_target^-1, w >= 0: the rotation from the target frame to the body."""
    return normalise_f(multiply_f(q, conjugate_f(q_target)))


def angle_rad_f(q_e: Vec) -> float:
    """Rotation angle of a quaternion, [0, pi]."""
    x, y, z, w = q_e
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def propagate_f(q: Vec, w: Vec, dt: float) -> tuple[float, ...]:
    """Exact propagation with a constant body rate w (rad/s, body axes) over dt:
    q(t+dt) = [w/|w| sin(|w|dt/2), cos(|w|dt/2)] (x) q, the solution of dq/dt = 1/2 [w; 0] (x) q.
    (``q`` itself, as a tuple, when |w| dt < 1e-12.)"""
    n = norm_f(w)
    if n * dt < 1e-12:
        return tuple(q)
    w0, w1, w2 = w
    dq = from_axis_angle_f((w0 / n, w1 / n, w2 / n), n * dt)
    return normalise_f(multiply_f(dq, q))


# ------------------------------------------------------------------------------ numpy forms

def skew(v: np.ndarray) -> np.ndarray:
    """[v x], so that skew(a) @ b = a x b."""
    v0, v1, v2 = as_floats(v)
    return np.array([[0.0, -v2, v1], [v2, 0.0, -v0], [-v1, v0, 0.0]])


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors: the same products and differences as ``np.cross`` (so the same
    bits), without its axis handling, which costs 10 us a call."""
    return np.array(cross_f(as_floats(a), as_floats(b)))


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p (x) q with A(p (x) q) = A(p) A(q)."""
    return np.array(multiply_f(as_floats(p), as_floats(q)))


def conjugate(q: np.ndarray) -> np.ndarray:
    return np.array(conjugate_f(as_floats(q)))


def normalise(q: np.ndarray) -> np.ndarray:
    return np.array(normalise_f(np.asarray(q, dtype=float).tolist()))


def to_dcm(q: np.ndarray) -> np.ndarray:
    return np.array(to_dcm_f(as_floats(q))).reshape(3, 3)


def from_dcm(a: np.ndarray) -> np.ndarray:
    """Quaternion of a DCM (Shepperd's method: the largest of w, x, y, z first)."""
    return np.array(from_dcm_f(np.asarray(a, dtype=float).ravel().tolist()))


def from_axis_angle(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    return np.array(from_axis_angle_f(np.asarray(axis, dtype=float).tolist(), float(angle_rad)))


def error(q_target: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Error quaternion q_e = q (x) q_target^-1: the rotation from the target frame to the body."""
    return np.array(error_f(as_floats(q_target), as_floats(q)))


def angle_rad(q_e: np.ndarray) -> float:
    """Rotation angle of a quaternion, [0, pi]."""
    return angle_rad_f(as_floats(q_e))


def propagate(q: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """Exact propagation with a constant body rate w (rad/s, body axes) over dt:
    q(t+dt) = [w/|w| sin(|w|dt/2), cos(|w|dt/2)] (x) q, the solution of dq/dt = 1/2 [w; 0] (x) q.
    Returns ``q`` itself when |w| dt < 1e-12."""
    wf = as_floats(w)
    if norm_f(wf) * dt < 1e-12:
        return q
    return np.array(propagate_f(as_floats(q), wf, dt))
