"""Gravity-gradient torque, the onboard model (a known torque for the estimator and propagator).

    T_gg = 3 GM / |r|^5  (r_b x J r_b),    r_b = A_BI r_eci       (N m, body axes)

(Wertz, "Spacecraft Attitude Determination and Control", 1978, eq. 17-48; point-mass Earth,
GM = 3.986004418e14 m^3/s^2, WGS-84, as flightsw/adcs/control/reference.py).  At the 500 km orbit
with J = diag(0.40, 0.45, 0.30) kg m^2 it is of order 1e-7 N m off the principal attitudes.
"""
from __future__ import annotations

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control.reference import EarthModel

GM_M3_S2 = EarthModel().gm_m3_s2


def gravity_gradient_torque(q_bi: np.ndarray, r_eci_m: np.ndarray, inertia_kgm2: np.ndarray) -> np.ndarray:
    r_b = quat.to_dcm(q_bi) @ np.asarray(r_eci_m, dtype=float)
    r2 = float(r_b @ r_b)
    return 3.0 * GM_M3_S2 / (r2 * r2 * r2 ** 0.5) * quat.cross3(r_b, np.asarray(inertia_kgm2) @ r_b)
