"""Stage 4b of the 1 Hz cycle: the torquers' dipole by mode, for the next 1 s magnetic period.

    SAFE            B-dot on the latest coil-free magnetometer sample (none if it is older than
                    one period or FDIR excluded the magnetometer)
    pointing modes  cross-product momentum dumping m = K (h_w x B) / |B|^2
                    (flightsw/adcs/control/momentum_dump.py), only when the wheel momentum asks for it
                    (above DUMP_START_MNMS or FDIR's request, until below DUMP_STOP_MNMS) and the
                    whole next period is predicted in eclipse (no coil current in the penumbra)
    no estimate     none (a pointing mode between an FDIR re-initialisation and the EKF's restart)

Reads: ``CycleInputs``, ``ModeDecision``, FDIR's excluded sensors. Writes: a dipole (A m^2, body),
which only the coil command owner (flightsw/adcs/stages/coil_command.py) turns into on-times.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from bus.contract import MAGNETIC_PERIOD_TICKS
from flightsw.adcs.control.bdot import BdotController, BdotParams
from flightsw.adcs.control.momentum_dump import MomentumDumpParams, dump_dipole
from flightsw.adcs.modes import SAFE
from flightsw.adcs.stages.estimation import field_body_t
from flightsw.adcs.stages.records import CycleInputs, ModeDecision


class MagneticControl:
    def __init__(self, params: dict[str, float], sun) -> None:
        self._params, self.sun = params, sun
        self.bdot = BdotController(BdotParams(gain_nms=params["BDOT_GAIN"]))
        self._dumping = False

    def apply_params(self) -> None:
        if self.bdot.params.gain_nms != self._params["BDOT_GAIN"]:
            self.bdot.params = replace(self.bdot.params, gain_nms=self._params["BDOT_GAIN"])

    def dipole(self, x: CycleInputs, d: ModeDecision, excluded: set[str]) -> np.ndarray:
        """The dipole of the next period (A m^2, body axes)."""
        if d.entered_safe:
            self.bdot.reset()
        if d.mode == SAFE:
            out = self.bdot.update(self._clean_b_tesla(x.tick, x.mag, excluded))
            return out.dipole_sbc_am2 if out.valid else np.zeros(3)
        if d.q_est is None:
            return np.zeros(3)
        return self._dump(x.t, x.h_w, d.dump_requested, x.mag)

    @staticmethod
    def _clean_b_tesla(tick: int, mag, excluded: set[str]) -> np.ndarray | None:
        if mag is None or "MAG" in excluded or mag.sample_tick <= tick - MAGNETIC_PERIOD_TICKS:
            return None
        return field_body_t(mag)

    def _dump(self, t: float, h_w: np.ndarray, requested: bool, mag) -> np.ndarray:
        p = self._params
        h_mnms = float(np.linalg.norm(h_w)) * 1e3
        if h_mnms > p["DUMP_START_MNMS"] or requested:
            self._dumping = True
        elif h_mnms < p["DUMP_STOP_MNMS"]:
            self._dumping = False
        next_start = (math.floor(t) + 1.0)
        dark = self.sun.eclipse(next_start) and self.sun.eclipse(next_start + 1.0)
        b = field_body_t(mag)
        if not (self._dumping and dark) or not b.any():
            return np.zeros(3)
        return dump_dipole(h_w, b, MomentumDumpParams(gain_per_s=p["DUMP_GAIN"]))
