"""ADCS modes: a state machine whose every transition has one written condition.

    SAFE     detumbling with B-dot (the boot mode and every fault's fallback)
    NOMINAL  sun tracking, -Y panel to the Sun; sub-mode COARSE (CSS) or FINE (FSS);
             momentum dumping in eclipse only
    IMAGING  nadir with forward motion compensation (factor K, optional roll offset)
    TARGET   boresight (+Z) on a ground point

Transitions, checked once per ADCS cycle in this order:
    any -> SAFE          FDIR asks for it (a fault whose response is safe mode)
    SAFE -> NOMINAL      |w_BO| < detumble_rate for detumble_hold_s, and the estimator converged
    NOMINAL -> IMAGING   a scheduled imaging window is open (and the spacecraft is not in SAFE)
    NOMINAL -> TARGET    a scheduled target window is open
    IMAGING/TARGET -> NOMINAL   the window closed
    COARSE -> FINE       FSS valid and sun-pointing error < fine_entry_deg
    FINE -> COARSE       FSS invalid (eclipse) or sun-pointing error > fine_exit_deg
A ground command may ask for SAFE at any time, and for NOMINAL unless the spacecraft is in SAFE with
its latest |w_BO| estimate at or above detumble_rate (``refusal``: B-dot must finish the detumbling; with no
estimate yet there is no rate to hold against, and the command is the ground's call). The checks
above still apply next cycle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

SAFE, NOMINAL, IMAGING, TARGET = "SAFE", "NOMINAL", "IMAGING", "TARGET"
MODES = (SAFE, NOMINAL, IMAGING, TARGET)
MODE_IDS = {m: i for i, m in enumerate(MODES)}
COARSE, FINE = "COARSE", "FINE"


@dataclass(frozen=True)
class Window:
    """A scheduled pointing window from the scenario timeline: the mode holds from ``start_s`` to
    ``end_s``; the first ``approach_s`` are the slew onto the target, the rest is the pass. Every field
    comes from the scenario's ``[[window]]`` table, whose schema owns the ranges and the defaults
    (tools/scenario.py, ``WINDOW_SCHEMA``)."""
    mode: str                    # IMAGING or TARGET
    start_s: float
    end_s: float
    approach_s: float            # s of the window spent slewing onto the target
    fmc_factor: float            # IMAGING: forward-motion compensation, ground speed / scan speed
    roll_deg: float              # IMAGING: roll offset of the strip
    lat_deg: float               # TARGET: the site, WGS-84 geodetic
    lon_deg: float
    alt_m: float


@dataclass
class ModeInputs:
    t_s: float
    rate_bo_rad_s: float | None        # |w_BO| estimate, None when unknown
    estimator_converged: bool
    fss_valid: bool
    sun_error_deg: float | None
    safe_requested: str | None = None  # the fault that asks for SAFE


@dataclass
class ModeManager:
    detumble_rate_rad_s: float
    detumble_hold_s: float
    fine_entry_deg: float
    fine_exit_deg: float
    windows: list[Window] = field(default_factory=list)
    mode: str = SAFE
    submode: str = COARSE
    since_s: float = 0.0
    _slow_since: float | None = None
    history: list[tuple[float, str, str]] = field(default_factory=list)   # (t, mode, reason)

    def window(self, t_s: float) -> Window | None:
        return next((w for w in self.windows if w.start_s <= t_s < w.end_s), None)

    def _go(self, t_s: float, mode: str, reason: str) -> None:
        if mode != self.mode:
            self.mode, self.since_s = mode, t_s
            self.history.append((t_s, mode, reason))
            if mode == NOMINAL:
                self.submode = COARSE

    def refusal(self, mode: str, rate_bo_rad_s: float | None) -> str | None:
        """Why a ground request for ``mode`` is refused now (None: it is not), given the latest
        |w_BO| estimate (rad/s, None when unknown)."""
        if mode not in (SAFE, NOMINAL):
            return f"mode {mode!r} cannot be commanded; IMAGING and TARGET come from the schedule"
        if mode == NOMINAL and self.mode == SAFE and rate_bo_rad_s is not None \
                and rate_bo_rad_s >= self.detumble_rate_rad_s:
            return (f"still tumbling: |w_BO| {math.degrees(rate_bo_rad_s):.2f} deg/s, expected below "
                    f"DETUMBLE_RATE_DEG_S {math.degrees(self.detumble_rate_rad_s):.2f}; SAFE detumbles first")
        return None

    def request(self, t_s: float, mode: str, reason: str) -> None:
        """A ground command or FDIR asking for a mode."""
        if mode not in (SAFE, NOMINAL):
            raise ValueError(self.refusal(mode, None))
        if mode == SAFE:
            self._slow_since = None       # a commanded SAFE holds for the detumble hold at least
        self._go(t_s, mode, reason)

    def update(self, x: ModeInputs) -> str:
        """Apply the transition conditions; returns the mode for this cycle."""
        if x.safe_requested:
            self._go(x.t_s, SAFE, x.safe_requested)
            self._slow_since = None
            return self.mode
        if self.mode == SAFE:
            slow = x.rate_bo_rad_s is not None and x.rate_bo_rad_s < self.detumble_rate_rad_s
            if not slow:
                self._slow_since = None
            elif self._slow_since is None:
                self._slow_since = x.t_s
            if slow and x.estimator_converged and x.t_s - self._slow_since >= self.detumble_hold_s:
                self._go(x.t_s, NOMINAL, "detumbled")
            return self.mode
        w = self.window(x.t_s)
        if self.mode == NOMINAL and w is not None:
            self._go(x.t_s, w.mode, "scheduled window")
        elif self.mode in (IMAGING, TARGET) and (w is None or w.mode != self.mode):
            self._go(x.t_s, NOMINAL, "window closed")
        if self.mode == NOMINAL:
            if self.submode == COARSE and x.fss_valid and x.sun_error_deg is not None \
                    and x.sun_error_deg < self.fine_entry_deg:
                self.submode = FINE
            elif self.submode == FINE and (not x.fss_valid or (x.sun_error_deg or 0.0) > self.fine_exit_deg):
                self.submode = COARSE
        return self.mode
