"""Onboard attitude algebra (the flight software's own; it never imports the plant).

Same convention as the plant (plant/dynamics.py), so telemetry compares directly: scalar last,
q = [x, y, z, w] = [e sin(phi/2), cos(phi/2)], ``q_ba`` is frame b relative to frame a, its DCM
maps a-components to b-components, A(q) = (w^2 - |e|^2) I + 2 e e^T - 2 w [e x], and the
product is Shuster's, A(p (x) q) = A(p) A(q) (Markley & Crassidis 2014, Ch. 2).
"""
from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """[v x], so that skew(a) @ b = a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors: the same products and differences as ``np.cross`` (so the same
    bits), without its axis handling, which costs 10 us a call."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """p (x) q with A(p (x) q) = A(p) A(q)."""
    pv, pw, qv, qw = p[:3], p[3], q[:3], q[3]
    v = pw * qv + qw * pv - cross3(pv, qv)
    return np.array([v[0], v[1], v[2], pw * qw - pv @ qv])


def conjugate(q: np.ndarray) -> np.ndarray:
    return np.array([-q[0], -q[1], -q[2], q[3]])


def normalise(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def to_dcm(q: np.ndarray) -> np.ndarray:
    e, w = q[:3], q[3]
    return (w * w - e @ e) * np.eye(3) + 2.0 * np.outer(e, e) - 2.0 * w * skew(e)


def from_dcm(a: np.ndarray) -> np.ndarray:
    """Quaternion of a DCM (Shepperd's method: the largest of w, x, y, z first)."""
    tr = np.trace(a)
    cands = [tr, a[0, 0], a[1, 1], a[2, 2]]
    i = int(np.argmax(cands))
    if i == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = np.array([(a[1, 2] - a[2, 1]) / (4 * w), (a[2, 0] - a[0, 2]) / (4 * w), (a[0, 1] - a[1, 0]) / (4 * w), w])
    elif i == 1:
        x = 0.5 * np.sqrt(1.0 + 2 * a[0, 0] - tr)
        q = np.array([x, (a[0, 1] + a[1, 0]) / (4 * x), (a[0, 2] + a[2, 0]) / (4 * x), (a[1, 2] - a[2, 1]) / (4 * x)])
    elif i == 2:
        y = 0.5 * np.sqrt(1.0 + 2 * a[1, 1] - tr)
        q = np.array([(a[0, 1] + a[1, 0]) / (4 * y), y, (a[1, 2] + a[2, 1]) / (4 * y), (a[2, 0] - a[0, 2]) / (4 * y)])
    else:
        z = 0.5 * np.sqrt(1.0 + 2 * a[2, 2] - tr)
        q = np.array([(a[0, 2] + a[2, 0]) / (4 * z), (a[1, 2] + a[2, 1]) / (4 * z), z, (a[0, 1] - a[1, 0]) / (4 * z)])
    return normalise(q)


def from_axis_angle(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.array([*(axis * np.sin(angle_rad / 2)), np.cos(angle_rad / 2)])


def error(q_target: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Error quaternion q_e = q (x) q_target^-1: the rotation from the target frame to the body."""
    return normalise(multiply(q, conjugate(q_target)))


def angle_rad(q_e: np.ndarray) -> float:
    """Rotation angle of a quaternion, [0, pi]."""
    return 2.0 * float(np.arctan2(np.linalg.norm(q_e[:3]), abs(q_e[3])))


def propagate(q: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """Exact propagation with a constant body rate w (rad/s, body axes) over dt:
    q(t+dt) = [w/|w| sin(|w|dt/2), cos(|w|dt/2)] (x) q, the solution of dq/dt = 1/2 [w; 0] (x) q."""
    n = np.linalg.norm(w)
    if n * dt < 1e-12:
        return q
    dq = from_axis_angle(w / n, n * dt)
    return normalise(multiply(dq, q))
