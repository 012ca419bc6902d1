"""Stage 4a: attitude control, quaternion feedback on the mode's reference (10 Hz; 1 Hz with CTRL_FAST 0).

The attitude and rate come from the caller (the momentum-propagated estimate at 10 Hz, the EKF's at
1 Hz); the reference is sampled once (flightsw/adcs/stages/attitude_reference.py); the wheels cancel
the known and estimated external torque (CTRL_DIST_FF), held fixed in inertial axes since the last
estimate. The slew-rate limit is APPR_RATE_DEG_S in IMAGING and TARGET (what the star tracker
follows), CTRL_MAX_RATE_DEG_S else; the controller flies the mass model the EKF has learnt.

Reads: the estimate, the measured wheel speeds, the mass model. Writes: one ``ControlOutput``,
which only the wheel command owner (flightsw/adcs/stages/wheel_command.py) turns into commands.
"""
from __future__ import annotations

import math

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control.attitude_control import AttitudeControlParams, QuaternionFeedback
from flightsw.adcs.modes import IMAGING, TARGET
from flightsw.adcs.stages.attitude_reference import AttitudeReference
from flightsw.adcs.stages.records import ControlOutput

DEG = math.pi / 180.0


class AttitudeControlStage:
    def __init__(self, params: dict[str, float], reference: AttitudeReference) -> None:
        self._params, self.reference = params, reference
        self._ctrl: tuple[tuple, QuaternionFeedback] | None = None

    def controller(self, mode: str, period_s: float, inertia: np.ndarray) -> QuaternionFeedback:
        """The quaternion feedback of the current parameters and mass model ``inertia`` (kept while
        they do not change)."""
        p = self._params
        rate = p["CTRL_MAX_RATE_DEG_S"]
        if mode in (IMAGING, TARGET):
            rate = min(rate, p["APPR_RATE_DEG_S"])
        j = tuple(map(tuple, inertia))
        key = (p["CTRL_WN"], p["CTRL_ZETA"], rate, period_s, j)
        if self._ctrl is None or self._ctrl[0] != key:
            self._ctrl = (key, QuaternionFeedback(AttitudeControlParams(
                natural_frequency_rad_s=key[0], damping_ratio=key[1], max_slew_rate_rad_s=rate * DEG,
                period_s=period_s, inertia_sbc_kgm2=j)))
        return self._ctrl[1]

    def step(self, t: float, mode: str, q: np.ndarray, w: np.ndarray, w_speed: np.ndarray, period_s: float,
             inertia: np.ndarray, torque_i: np.ndarray) -> ControlOutput:
        """One control step at onboard time ``t``: ``q``, ``w`` the attitude and rate (rad/s, body),
        ``w_speed`` the wheel speeds (rad/s), ``torque_i`` the known external torque (N m, inertial)."""
        s = self.reference.sample(t, mode, self._params["CTRL_FF_LEAD_S"], period_s)
        dist = quat.to_dcm(q) @ torque_i if self._params["CTRL_DIST_FF"] else None
        cmd = self.controller(mode, period_s, inertia).update(
            q, w, s.target.q_ti, s.target.w_ti_t, wheel_speed_rad_s=w_speed, dw_ti_t=s.dw_ti_t, disturbance_nm=dist)
        return ControlOutput(s.target, cmd)
