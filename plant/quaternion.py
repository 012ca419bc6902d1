"""The plant's attitude algebra: quaternions, attitude matrices and 3x3 products on plain floats.

Convention (every function here, and the plant's state: plant/dynamics.py)
    Scalar last, ``q = [x, y, z, w] = [e sin(phi/2), cos(phi/2)]``, ``q_bi`` the attitude of the body
    frame (SBC) relative to the inertial frame.  Its direction cosine matrix ``A(q)`` maps inertial
    components to body components, ``v_sbc = A(q_bi) v_i``, with
    ``A(q) = (w^2 - |e|^2) I + 2 e e^T - 2 w [e x]`` (Markley & Crassidis, "Fundamentals of
    Spacecraft Attitude Determination and Control", 2014, Ch. 2).  The product is theirs
    (Shuster's order), ``A(p (x) q) = A(p) A(q)``, so ``q_ci = q_cb (x) q_bi``.  The same four
    numbers read as a Hamilton quaternion ``[w, x, y, z]`` rotate body vectors into the
    inertial frame (``A = R_hamilton^T``).

The flight software has its own algebra in the same convention (flightsw/adcs/quaternion.py), kept
apart on purpose: the plant is the truth and never imports the flight software, nor the flight
software the plant (docs/design.md), so a fault in one cannot hide in the other.  The few
lines both write alike (the product) are the convention, written twice.
"""
from __future__ import annotations

import math
from typing import Sequence

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

# The flight software writes the same product (flightsw/adcs/quaternion.py): kept apart on purpose,
# see the module docstring.
def quat_multiply(p: Sequence[float], q: Sequence[float]) -> Quat:
    """``p (x) q`` (Markley & Crassidis Ch. 2, scalar last): ``A(p (x) q) = A(p) A(q)``.

    ``[p_w q_v + q_w p_v - p_v x q_v; p_w q_w - p_v . q_v]``.
    """
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + qw * px - (py * qz - pz * qy),
            pw * qy + qw * py - (pz * qx - px * qz),
            pw * qz + qw * pz - (px * qy - py * qx),
            pw * qw - (px * qx + py * qy + pz * qz))


def quat_conjugate(q: Sequence[float]) -> Quat:
    """Inverse of a unit quaternion, ``[-e, w]``: ``A(q*) = A(q)^T``."""
    return (-q[0], -q[1], -q[2], q[3])


def quat_normalise(q: Sequence[float]) -> Quat:
    """``q / |q|``; raises ValueError for a zero or non-finite quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"quaternion must be finite and non-zero, got {tuple(q)!r}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_from_axis_angle(axis: Sequence[float], angle_rad: float) -> Quat:
    """``[e sin(phi/2), cos(phi/2)]``: a frame rotated by ``phi`` about ``e`` from the reference."""
    ex, ey, ez = axis
    n = math.sqrt(ex * ex + ey * ey + ez * ez)
    s = math.sin(0.5 * angle_rad) / n
    return (ex * s, ey * s, ez * s, math.cos(0.5 * angle_rad))


def quat_to_dcm(q: Sequence[float]) -> Mat3:
    """Attitude matrix ``A(q)`` (rows), ``v_b = A v_i`` (Markley & Crassidis Ch. 2)."""
    x, y, z, w = q
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, xz, yz, xw, yw, zw = x * y, x * z, y * z, x * w, y * w, z * w
    return ((ww + xx - yy - zz, 2.0 * (xy + zw), 2.0 * (xz - yw)),
            (2.0 * (xy - zw), ww - xx + yy - zz, 2.0 * (yz + xw)),
            (2.0 * (xz + yw), 2.0 * (yz - xw), ww - xx - yy + zz))


def dcm_to_quat(a: Sequence[Sequence[float]]) -> Quat:
    """Quaternion of an attitude matrix, ``w >= 0`` (Shepperd's method, as in Markley & Crassidis Ch. 2)."""
    a00, a01, a02 = a[0]
    a10, a11, a12 = a[1]
    a20, a21, a22 = a[2]
    tr = a00 + a11 + a22
    k = max(range(4), key=lambda i: (a00, a11, a22, tr)[i])
    if k == 3:
        x, y, z, w = a12 - a21, a20 - a02, a01 - a10, 1.0 + tr
    elif k == 0:
        x, y, z, w = 1.0 + 2.0 * a00 - tr, a01 + a10, a02 + a20, a12 - a21
    elif k == 1:
        x, y, z, w = a10 + a01, 1.0 + 2.0 * a11 - tr, a12 + a21, a20 - a02
    else:
        x, y, z, w = a20 + a02, a21 + a12, 1.0 + 2.0 * a22 - tr, a01 - a10
    q = quat_normalise((x, y, z, w))
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def mat_vec(m: Sequence[Sequence[float]], v: Sequence[float]) -> Vec3:
    """``m v`` for a 3x3 matrix given by rows."""
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def mat_t_vec(m: Sequence[Sequence[float]], v: Sequence[float]) -> Vec3:
    """``m^T v`` for a 3x3 matrix given by rows."""
    return (m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2])


__all__ = [
    "Vec3", "Quat", "Mat3", "quat_multiply", "quat_conjugate", "quat_normalise", "quat_from_axis_angle",
    "quat_to_dcm", "dcm_to_quat", "mat_vec", "mat_t_vec",
]
