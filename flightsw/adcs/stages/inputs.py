"""Stage 1 of the 1 Hz cycle: every driver read once, into one ``CycleInputs`` record.

Also the only reader of the wheel telemetry for the 10 Hz control step (``wheel_speeds``): each new
RW_TLM point goes into the measured-momentum history (flightsw/adcs/estimation/wheel_momentum.py)
that estimation and control read back, and into the friction estimators
(flightsw/adcs/wheel_health.py) that FDIR reads.

Measurements: every valid sample taken since the estimator's last one (FUSE_ALL_SAMPLES; else the
latest of each sensor), FDIR-excluded sensors left out, the CSS only when no FSS sample is used
(coarse and biased by albedo: its latest sample only), grouped by sample tick, oldest first.
"""
from __future__ import annotations

import math

import numpy as np

from flightsw.adcs.estimation.measurement_model import VectorMeasurement
from flightsw.adcs.estimation.wheel_momentum import WheelMomentumHistory
from flightsw.adcs.stages.records import CycleInputs
from flightsw.adcs.wheel_health import ROTOR_INERTIA_KG_M2 as WHEEL_IW, WheelFrictionEstimator
from bus.contract import MAGNETIC_PERIOD_TICKS, TICK_S
from bus.nodes import AXES

RPM = 2.0 * math.pi / 60.0
DEG = math.pi / 180.0
SENSOR_DRIVERS = (("mag", "MAG"), ("css", "CSS"), ("fss", "FSS"), ("str", "STR"))


class InputStage:
    """Reads the drivers ``d`` (wheel, mag, css, fss, str, mtq, hb) with the onboard models."""

    def __init__(self, drivers: dict, orbit, field, sun, params: dict[str, float]) -> None:
        self.d, self.orbit, self.field, self.sun = drivers, orbit, field, sun
        self.friction = {a: WheelFrictionEstimator(params["WHEEL_FRIC_TAU_S"]) for a in AXES}
        self.wheel_h = WheelMomentumHistory(WHEEL_IW, params["WHEEL_TLM_LAG_S"])

    def apply_params(self, p: dict[str, float]) -> None:
        for est in self.friction.values():
            est.filter_s = p["WHEEL_FRIC_TAU_S"]
        self.wheel_h.lag_s = p["WHEEL_TLM_LAG_S"]

    def wheel_speeds(self) -> tuple[np.ndarray, dict[str, float]]:
        """Measured wheel speeds (rad/s, and rpm by axis); each new telemetry point goes to ``wheel_h``."""
        tlm = self.d["wheel"].telemetry
        rpm = {a: tlm[a].speed_rpm for a in AXES}
        w = np.array([rpm[a] * RPM for a in AXES])
        for i, a in enumerate(AXES):
            if tlm[a].tick >= 0:
                self.wheel_h.note(i, tlm[a].tick * TICK_S, w[i])
        return w, rpm

    def read(self, tick: int, p: dict[str, float], excluded: set[str], since_tick: int | None) -> CycleInputs:
        """Everything the cycle uses from the drivers, read at once. ``excluded``: the sensors FDIR
        leaves out; ``since_tick``: the estimator's last sample tick (None: one period back)."""
        w_speed, rpm = self.wheel_speeds()
        hb, tlm_w = self.d["hb"], self.d["wheel"].telemetry
        return CycleInputs(
            tick=tick, t=tick * TICK_S, orbit=self.orbit.state(tick), w_speed=w_speed, rpm=rpm,
            h_w=w_speed * WHEEL_IW, meas=self._measurements(tick, p, excluded, since_tick),
            silent={n for n in hb.nodes if hb.silent(n, round(p["HB_TIMEOUT_S"] / TICK_S))},
            friction={a: self.friction[a].update(tlm_w[a].tick, tlm_w[a].speed_rpm, tlm_w[a].duty_fraction)
                      for a in AXES if tlm_w[a].tick >= 0},
            frozen={name for key, name in SENSOR_DRIVERS
                    if p["FROZEN_SAMPLES"] and self.d[key].repeats >= p["FROZEN_SAMPLES"]},
            sensor_ok=self._sensor_ok(tick, p), open_coils=self.d["mtq"].open_coils,
            fss_valid=self.d["fss"].valid, mag=self.d["mag"].clean_sample,
            wheels_reporting=all(tlm_w[a].tick >= 0 for a in AXES))

    def _measurements(self, tick: int, p: dict[str, float], excluded: set[str],
                      since_tick: int | None) -> list[tuple[int, list[VectorMeasurement]]]:
        since = since_tick if since_tick is not None else tick - MAGNETIC_PERIOD_TICKS
        pick = (lambda xs: xs) if p["FUSE_ALL_SAMPLES"] else (lambda xs: xs[-1:])
        out: dict[int, list[VectorMeasurement]] = {}

        def add(k: int, m: VectorMeasurement) -> None:
            out.setdefault(k, []).append(m)
        if p["USE_MAG"] and "MAG" not in excluded:
            for s in pick([s for s in self.d["mag"].samples_since(since) if s.clean]):
                b_ref = self.field.b_eci_nt(s.sample_tick * TICK_S)
                sigma = self.d["mag"].noise_sigma_nt / max(np.linalg.norm(s.b_sbc_nt), 1.0)
                add(s.sample_tick, VectorMeasurement(s.b_sbc_nt, b_ref, sigma, "MAG"))
        fss = self.d["fss"]
        used_fss = False
        if p["USE_FSS"] and "FSS" not in excluded and not fss.stale(tick):
            for s in pick(fss.samples_since(since)):
                add(s.sample_tick, VectorMeasurement(s.sun_sbc, self._sun_eci(s.sample_tick), s.sigma_rad, "FSS"))
                used_fss = True
        css = self.d["css"]
        if not used_fss and p["USE_CSS"] and "CSS" not in excluded and css.valid:
            for s in css.samples_since(since)[-1:]:
                add(s.sample_tick, VectorMeasurement(s.sun_sbc, self._sun_eci(s.sample_tick), css.sigma_rad, "CSS"))
        st = self.d["str"]
        if p["USE_STR"] and "STR" not in excluded and not st.stale(tick):
            for s in pick(st.samples_since(since)):
                for i in range(3):
                    add(s.sample_tick, VectorMeasurement(s.body_sbc[i], s.ref_eci[i], p["STR_SIGMA_DEG"] * DEG, "STR"))
        return sorted(out.items())

    def _sun_eci(self, tick: int) -> np.ndarray:
        """The onboard Sun direction (J2000, unit) seen from the onboard orbit position at ``tick``."""
        t = tick * TICK_S
        return self.sun.direction_eci(t, self.orbit.eci(t)[0])

    def _sensor_ok(self, tick: int, p: dict[str, float]) -> dict[str, bool]:
        """A sun sensor or the tracker may rightly have no solution (eclipse, exclusion): only a silent
        device (no frame for STALE_S) is a fault for them; the magnetometer must also be valid."""
        stale = round(p["STALE_S"] / TICK_S)
        ok = {}
        for key, name in SENSOR_DRIVERS:
            drv = self.d[key]
            fresh = drv.last_frame_tick >= 0 and tick - drv.last_frame_tick <= stale
            ok[name] = fresh and (drv.last_tick >= 0 and tick - drv.last_tick <= stale if key == "mag" else True)
        return ok
