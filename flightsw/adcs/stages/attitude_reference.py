"""The attitude reference of each pointing mode, sampled once per control step.

    NOMINAL  sun tracking (flightsw/adcs/control/reference.py ``sun_tracking``)
    IMAGING  forward-motion compensated nadir over the window (``fmc_imaging``), the FMC pitch law
             centred on the strip so its pitch-rate transient has settled when the strip begins
    TARGET   the boresight on the window's ground point (``target_tracking``)
    SAFE     none

A control step needs the reference at its own time t (attitude and rate) and the reference
acceleration for the tracking feed-forward, a central difference over one control period P at
t + lead (CTRL_FF_LEAD_S, never past the window)::

    dw/dt = (w(t + lead + P/2) - w(t + lead - P/2)) / P

The later sample of one step is the earlier of the next (t + P + lead - P/2 = t + lead + P/2), so it
is kept and used again when the next step asks for the same instant (in floating point the two sums
may differ in the last bit, 1e-13 s: the kept one is used). ``sample`` so computes two references
per step where three were computed before, each once, and hands the step one ``ReferenceSample``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flightsw.adcs.control import reference as ref
from flightsw.adcs.modes import IMAGING, SAFE, TARGET, ModeManager

DEG = math.pi / 180.0
SAME_INSTANT_S = 1e-9         # two sample times closer than this are one instant (the sums t + lead +- P/2
                              # of consecutive steps differ by at most a few ulp, 1e-13 s at t = 1000 s)


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """One control step's reference: the target at the step's time and its rate's derivative (rad/s^2)."""
    target: ref.Reference
    dw_ti_t: np.ndarray


class AttitudeReference:
    def __init__(self, orbit, sun, modes: ModeManager) -> None:
        self.orbit, self.sun, self.modes = orbit, sun, modes
        self._kept: tuple[str, float, np.ndarray] | None = None      # (mode, t, w_ti_t) of the last later sample
        self._last_target: tuple[str, np.ndarray] | None = None      # the previous step's (mode, w_ti_t)
        self.computed = 0                                            # references computed, for the profile

    def at(self, t: float, mode: str) -> ref.Reference | None:
        """The target attitude and rate of ``mode`` at onboard time ``t`` s, from the onboard orbit and
        sun models; None in SAFE (no attitude target)."""
        if mode == SAFE:
            return None
        self.computed += 1
        r, v = self.orbit.eci(t)
        w = self.modes.window(t)
        if mode == IMAGING and w is not None:
            centre = 0.5 * (w.start_s + w.approach_s + w.end_s)
            return ref.fmc_imaging(r, v, t, centre, w.roll_deg * DEG,
                                   replace(ref.ReferenceParams(), fmc_factor=w.fmc_factor,
                                           fmc_window_s=2.0 * (centre - w.start_s)))
        if mode == TARGET and w is not None:
            return ref.target_tracking(r, v, t, w.lat_deg * DEG, w.lon_deg * DEG, w.alt_m, self.orbit.ecef_to_eci)
        return ref.sun_tracking(r, v, self.sun.direction_eci(t, r), t)

    def _rate_at(self, t: float, mode: str) -> np.ndarray:
        """w_ti_t at ``t``: the kept sample when it is of the same instant (to the rounding of the
        two sums that name it), else computed."""
        kept = self._kept
        if kept is not None and kept[0] == mode and abs(kept[1] - t) <= SAME_INSTANT_S:
            return kept[2]
        return np.asarray(self.at(t, mode).w_ti_t)

    def sample(self, t: float, mode: str, lead_s: float, period_s: float) -> ReferenceSample:
        """The reference of a control step at ``t`` in ``mode`` (not SAFE), with the feed-forward
        ``lead_s`` ahead (cut at the window's end); without lead, the difference from the last step."""
        target = self.at(t, mode)
        window = self.modes.window(t)
        if window is not None:  # never past the window: the reference changes law there
            lead_s = max(0.0, min(lead_s, window.end_s - period_s - t))
        dw = np.zeros(3)
        if lead_s > 0.0:
            t1 = t + lead_s + 0.5 * period_s
            w0 = self._rate_at(t + lead_s - 0.5 * period_s, mode)
            w1 = self._rate_at(t1, mode)
            self._kept = (mode, t1, w1)
            dw = (w1 - w0) / period_s
        elif self._last_target is not None and self._last_target[0] == mode:
            dw = (np.asarray(target.w_ti_t) - self._last_target[1]) / period_s
        self._last_target = (mode, np.asarray(target.w_ti_t))
        return ReferenceSample(target, dw)
