"""Stage 3 of the 1 Hz cycle: FDIR's detectors, then the mode state machine on the new estimate.

    |w_BO| = |w_BI - A(q_BI) A_OI^T [0, -n, 0]|     (rad/s; n the orbit rate, ORC -Y the orbit normal)
    sun error = acos(-(A(q_BI) s_I)_y)              (deg; NOMINAL points the -Y panel to the Sun)

Reads: ``CycleInputs``, the estimation stage's EKF (re-initialised here when FDIR asks for it).
Writes: its ``Fdir`` (flightsw/adcs/fdir.py) and ``ModeManager`` (flightsw/adcs/modes.py), the
``ModeDecision`` of the cycle; events MODE_CHANGE (and FDIR's own).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.fdir import Fdir, FdirLimits
from flightsw.adcs.modes import MODES, SAFE, ModeInputs, ModeManager, Window
from flightsw.adcs.stages.estimation import EstimationStage
from flightsw.adcs.stages.records import CycleInputs, ModeDecision

DEG = math.pi / 180.0
DIVERGE_WINDOW_S = 300.0      # two estimator divergences within this long send the ADCS to SAFE


def rate_bo_rad_s(q_bi: np.ndarray, w_bi: np.ndarray, orbit) -> float:
    """|w_BO| (rad/s) of the estimate against the orbit frame of ``orbit`` (an OrbitState)."""
    a_bo = quat.to_dcm(q_bi) @ orbit.a_oi.T
    return float(np.linalg.norm(w_bi - a_bo @ np.array([0.0, -orbit.orbit_rate_rad_s, 0.0])))


def fdir_limits(p: dict[str, float]) -> FdirLimits:
    """The FDIR thresholds from the ADCS parameters (mN m to N m)."""
    return FdirLimits(p["WHEEL_SAT_RPM"], p["WHEEL_LIMIT_RPM"], p["WHEEL_FRIC_MNM"] * 1e-3,
                      p["WHEEL_SEIZE_MNM"] * 1e-3, DIVERGE_WINDOW_S)


class ModeStage:
    def __init__(self, params: dict[str, float], windows: tuple[Window, ...], sun, emit: Callable) -> None:
        p = params
        self._params, self.sun, self.emit = params, sun, emit
        self.modes = ModeManager(p["DETUMBLE_RATE_DEG_S"] * DEG, p["DETUMBLE_HOLD_S"], p["FINE_ENTRY_DEG"],
                                 p["FINE_EXIT_DEG"], windows=list(windows))
        self.fdir = Fdir(emit, fdir_limits(p))
        self._last_mode = self.modes.mode
        self.last: ModeDecision | None = None     # the latest cycle's decision

    def apply_params(self) -> None:
        p, m, f = self._params, self.modes, self.fdir
        m.detumble_rate_rad_s, m.detumble_hold_s = p["DETUMBLE_RATE_DEG_S"] * DEG, p["DETUMBLE_HOLD_S"]
        m.fine_entry_deg, m.fine_exit_deg = p["FINE_ENTRY_DEG"], p["FINE_EXIT_DEG"]
        f.limits = fdir_limits(p)

    def request(self, t_s: float, mode_id: int) -> str:
        """A ground SET_MODE: the mode it leaves the ADCS in, or ValueError with the reason it is refused."""
        mode = MODES[mode_id]
        rate = None if self.last is None else self.last.rate_bo
        refusal = self.modes.refusal(mode, rate)
        if refusal:
            raise ValueError(refusal)
        self.modes.request(t_s, mode, "ground command")
        return self.modes.mode

    def decide(self, x: CycleInputs, est: EstimationStage) -> ModeDecision:
        """FDIR, then the mode state machine on the new estimate."""
        faults = self.fdir.check(x.t, x.sensor_ok, x.silent, x.rpm, est.ekf.healthy if est.ekf.initialised else True,
                                 x.open_coils, x.frozen, x.friction)
        if faults.reinitialise:
            est.reinitialise()
        ekf = est.ekf
        q_est = ekf.q_bi if ekf.initialised else None
        w_est = ekf.w_bi if ekf.initialised else None
        rate_bo = None if w_est is None else rate_bo_rad_s(q_est, w_est, x.orbit)
        converged = ekf.initialised and ekf.sigma_attitude_rad < self._params["CONVERGED_SIGMA_DEG"] * DEG
        sun_err = None
        if q_est is not None:
            sun_eci = self.sun.direction_eci(x.t, x.orbit.r_eci_m)
            sun_err = math.degrees(math.acos(max(-1.0, min(1.0, -(quat.to_dcm(q_est) @ sun_eci)[1]))))
        mode = self.modes.update(ModeInputs(x.t, rate_bo, converged, x.fss_valid, sun_err, faults.safe_reason))
        entered_safe = False
        if mode != self._last_mode:
            self.emit(x.t, "MODE_CHANGE", mode=mode, reason=self.modes.history[-1][2])
            entered_safe = mode == SAFE
            self._last_mode = mode
        self.last = ModeDecision(mode, q_est, w_est, rate_bo, faults.dump_requested, entered_safe)
        return self.last
