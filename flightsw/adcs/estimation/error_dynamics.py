"""The estimator's linearised error dynamics ``F`` (flightsw/adcs/estimation/ekf.py gives the
equations): the attitude block (Markley & Crassidis 2014, Ch. 6), the Jacobian of Euler's equation
for the rate, and the columns of the optional torque, residual-dipole and inertia states."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from flightsw.adcs import quaternion as quat


def error_dynamics_matrix(w_bi: np.ndarray, inertia: np.ndarray, h_wheels_sbc: np.ndarray,
                          inertia_inv: np.ndarray | None = None, torque_states: bool = False,
                          field_sbc_t: np.ndarray | None = None, moments_kg_m2: np.ndarray | None = None,
                          torque_sbc: np.ndarray | None = None) -> np.ndarray:
    """Continuous error-dynamics matrix ``F`` at rate ``w_bi`` (flightsw/adcs/estimation/ekf.py): 6x6,
    plus 3 torque-state columns with ``torque_states``, plus 3 dipole-state columns when the field
    ``field_sbc_t`` (T, body axes) is given, plus 3 inertia-state columns when the model's principal
    moments ``moments_kg_m2`` (``diag J``, kg m^2) and the total torque ``torque_sbc`` (N m) are.
    ``inertia`` is then the estimated ``J_e``."""
    w = np.asarray(w_bi, dtype=float)
    j = np.asarray(inertia, dtype=float)
    jinv = np.linalg.inv(j) if inertia_inv is None else inertia_inv
    wx = quat.skew(w)
    ld = j @ w + np.asarray(h_wheels_sbc, dtype=float)
    n = 6 + 3 * bool(torque_states) + 3 * (field_sbc_t is not None) + 3 * (moments_kg_m2 is not None)
    f = np.zeros((n, n))
    f[:3, :3] = -wx
    f[0, 3] = f[1, 4] = f[2, 5] = 1.0
    f[3:6, 3:6] = jinv @ (quat.skew(ld) - wx @ j)
    k = 6
    if torque_states:
        f[3:6, 6:9] = jinv
        k = 9
    if field_sbc_t is not None:
        f[3:6, k:k + 3] = -jinv @ quat.skew(np.asarray(field_sbc_t, dtype=float))
        k += 3
    if moments_kg_m2 is not None:
        if torque_sbc is None:
            raise ValueError("torque_sbc: the inertia-state columns need the total torque (N m, body axes)")
        d = np.asarray(moments_kg_m2, dtype=float)
        accel = jinv @ (np.asarray(torque_sbc, dtype=float) - quat.cross3(w, ld))
        f[3:6, k:k + 3] = -jinv @ (np.diag(d * accel) + wx * (d * w))
    return f


def error_dynamics_diagonal(w: Sequence[float], j: Sequence[float], jinv: Sequence[float],
                            hw: Sequence[float], n: int, torque_states: bool,
                            field: Sequence[float] | None, moments: Sequence[float] | None,
                            torque: Sequence[float]) -> np.ndarray:
    """:func:`error_dynamics_matrix` for a diagonal inertia (``j``, ``jinv``: the diagonals), written
    out on floats and made in one array.  With a diagonal J every entry of the numpy products is a
    single product (the others are exact zeros), so the entries are the same bits whichever way the
    products are summed (tests/flightsw/adcs/test_ekf_batched.py)."""
    w0, w1, w2 = w
    j0, j1, j2 = j
    k0, k1, k2 = jinv
    h0, h1, h2 = hw
    l0, l1, l2 = j0 * w0 + h0, j1 * w1 + h1, j2 * w2 + h2          # L = J w + h_w
    f = [0.0] * (n * n)
    f[0:6] = [-0.0, w2, -w1, 1.0, 0.0, 0.0]                        # -[w x], I
    f[n:n + 6] = [-w2, -0.0, w0, 0.0, 1.0, 0.0]
    f[2 * n:2 * n + 6] = [w1, -w0, -0.0, 0.0, 0.0, 1.0]
    # J^-1 ([L x] - [w x] J): [w x] J has entries wx_ik j_k
    r3, r4, r5 = 3 * n + 3, 4 * n + 3, 5 * n + 3
    f[r3:r3 + 3] = [k0 * (0.0 - 0.0 * j0), k0 * (-l2 - -w2 * j1), k0 * (l1 - w1 * j2)]
    f[r4:r4 + 3] = [k1 * (l2 - w2 * j0), k1 * (0.0 - 0.0 * j1), k1 * (-l0 - -w0 * j2)]
    f[r5:r5 + 3] = [k2 * (-l1 - -w1 * j0), k2 * (l0 - w0 * j1), k2 * (0.0 - 0.0 * j2)]
    c = 6                                                          # the next block's first column
    if torque_states:
        f[r3 + 3], f[r4 + 4], f[r5 + 5] = k0, k1, k2
        c = 9
    if field is not None:                                          # -J^-1 [B x]
        b0, b1, b2 = field
        m0, m1, m2 = -k0, -k1, -k2
        f[r3 + c - 3:r3 + c] = [m0 * 0.0, m0 * -b2, m0 * b1]
        f[r4 + c - 3:r4 + c] = [m1 * b2, m1 * 0.0, m1 * -b0]
        f[r5 + c - 3:r5 + c] = [m2 * -b1, m2 * b0, m2 * 0.0]
        c += 3
    if moments is not None:                                        # -J^-1 (D diag(a) + [w x] D diag(w))
        d0, d1, d2 = moments
        t0, t1, t2 = torque
        x0, x1, x2 = quat.cross_f((w0, w1, w2), (l0, l1, l2))
        a0, a1, a2 = k0 * (t0 - x0), k1 * (t1 - x1), k2 * (t2 - x2)
        u0, u1, u2 = d0 * w0, d1 * w1, d2 * w2
        m0, m1, m2 = -k0, -k1, -k2
        f[r3 + c - 3:r3 + c] = [m0 * (d0 * a0 + 0.0 * u0), m0 * (0.0 + -w2 * u1), m0 * (0.0 + w1 * u2)]
        f[r4 + c - 3:r4 + c] = [m1 * (0.0 + w2 * u0), m1 * (d1 * a1 + 0.0 * u1), m1 * (0.0 + -w0 * u2)]
        f[r5 + c - 3:r5 + c] = [m2 * (0.0 + -w1 * u0), m2 * (0.0 + w0 * u1), m2 * (d2 * a2 + 0.0 * u2)]
    return np.array(f).reshape(n, n)
