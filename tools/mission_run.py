"""The mission run behind `adcs sim` (kind mission): flight software against the plant in lockstep,
and the figures a pointing engineer asks for, measured against plant truth.

Definitions (summary.json):
    mode_timeline              the flight mode history: {mode, start_s, end_s}
    detumble_time_s            first time after which the true |w_BO| stays below 0.5 deg/s until
                               SAFE (B-dot) ends; the sun-acquisition slew that follows is faster
                               on purpose (2 deg/s)
    per window (the pass, after its approach slew), sampled every dynamics step:
      pointing_error_arcsec_*  3-axis angle between the true attitude and the flight's target
                               attitude (the 1 Hz target propagated with its own rate between cycles)
      stability_arcsec_s_p95   |w_BI - w_target| of the truth, i.e. the rate of the pointing error
      knowledge_error_arcsec_p95   angle between the EKF attitude and the truth at the 1 Hz cycles
    sun_tracking_error_deg_p95 angle between the true -Y axis and the Sun, in NOMINAL fine tracking
    torquer_on_time_in_sunlight_s   time any coil conducted while the plant was sunlit, in NOMINAL
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from bus import buslog
from bus.receiver import total_rejects
from flightsw.adcs import quaternion as quat
from flightsw.adcs.app import CYCLE_PHASE, PERIOD_TICKS
from flightsw.adcs.modes import MODES, NOMINAL
from tools import plots
from tools.flight_system import build_flight
from tools.plant_system import PlantSystem
from tools.scenario import Scenario

ARCSEC = 180.0 / math.pi * 3600.0
DETUMBLED_DEG_S = 0.5


def _angle(q1, q2) -> float:
    return quat.angle_rad(quat.error(np.asarray(q1), np.asarray(q2)))


class MissionRecorder:
    """Samples truth and flight telemetry during the run (tools may look at both sides)."""

    def __init__(self, system: PlantSystem, app, tick_s: float, telemetry: Path | None = None) -> None:
        """``telemetry``: CSV file that gets each ADCS-cycle row as it is taken (flushed, so an
        interrupted run leaves every row up to the interruption)."""
        self.s, self.app, self.tick_s = system, app, tick_s
        self.step_ticks = system.spacecraft.step_ticks
        self.fast: list[tuple] = []       # every dynamics step: t, mode, pointing err, rate err, rate_bo, sunlit, coils
        self.slow: list[dict] = []        # every ADCS cycle
        self.wheel_max_rpm = 0.0
        self._cycle_t = 0.0
        self._held: tuple | None = None   # a cycle step's truth, until the cycle publishes
        self._file = open(telemetry, "w", newline="") if telemetry is not None else None
        self._csv: csv.DictWriter | None = None

    def _write(self, row: dict) -> None:
        if self._file is None:
            return
        if self._csv is None:
            self._csv = csv.DictWriter(self._file, fieldnames=list(row))
            self._csv.writeheader()
        self._csv.writerow(row)
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            if self._csv is None:                    # no cycle ran: a readable, empty table
                self._file.write("t_s\n")
            self._file.close()
            self._file = None

    def on_tick(self, tick: int) -> None:
        app = self.app
        if self._held is not None and app.last_cycle_tick == self._held[0]:
            self._cycle_rows(*self._held[1])       # the cycle of that step has published its results
            self._held = None
        if tick % self.step_ticks:
            return
        truth, sc = self.s.truth, self.s.spacecraft
        rate_bo = float(np.linalg.norm(sc.rate_orc_sbc()))
        coils = any(self.s.torquer.applied) and self.s.torquer.coils_on(tick)
        wheel_rad_s = list(sc.gyro.wheel_speed_rad_s)
        self.wheel_max_rpm = max(self.wheel_max_rpm, max(abs(w) for w in wheel_rad_s) * 60 / (2 * math.pi))
        # the step that holds the ADCS 1 Hz cycle's release (it ran on this tick or just before):
        # its rows wait for the cycle's results (flightsw/scheduler.py spreads the cycle to tick 199)
        if tick % PERIOD_TICKS == CYCLE_PHASE - CYCLE_PHASE % self.step_ticks:
            release = tick - tick % PERIOD_TICKS + CYCLE_PHASE
            self._held = (release, (truth.t_s, truth.q_bi, truth.w_bi_sbc, truth.dcm_bi, truth.world,
                                    rate_bo, coils, wheel_rad_s, list(self.s.torquer.applied)))
            return
        self.fast.append(self._fast_row(truth.t_s, truth.q_bi, truth.w_bi_sbc, truth.world, rate_bo, coils))

    def _fast_row(self, t: float, q_bi, w_bi, world, rate_bo: float, coils: bool) -> tuple:
        tlm = self.app.tlm
        err = rate_err = float("nan")
        q_t, w_t = tlm.get("Q_TARGET"), tlm.get("W_TARGET")
        if isinstance(q_t, list) and isinstance(w_t, list):
            q_now = quat.propagate(np.asarray(q_t), np.asarray(w_t), t - self._cycle_t)
            err = _angle(q_now, q_bi)
            a_bt = quat.to_dcm(quat.error(q_now, q_bi))
            rate_err = float(np.linalg.norm(w_bi - a_bt @ np.asarray(w_t)))
        return (t, tlm.get("MODE", 0), err, rate_err, rate_bo, world.sunlit_fraction > 0, coils)

    def _cycle_rows(self, t: float, q_bi, w_bi, dcm_bi, world, rate_bo: float, coils: bool,
                    wheel_rad_s: list[float], mtq: list[int]) -> None:
        """The rows of a cycle's step, with the truth of that step and the cycle's telemetry."""
        tlm = self.app.tlm
        self._cycle_t = t
        fast = self._fast_row(t, q_bi, w_bi, world, rate_bo, coils)
        self.fast.append(fast)
        row = {"t_s": t, "mode": MODES[int(tlm.get("MODE", 0))], "submode": tlm.get("SUBMODE"),
               "rate_bo_true_deg_s": math.degrees(rate_bo),
               "rate_bo_est_deg_s": tlm.get("RATE_BO_DEG_S"),
               "knowledge_err_arcsec": (_angle(tlm["Q_EST"], q_bi) * ARCSEC
                                        if isinstance(tlm.get("Q_EST"), list) else None),
               "sigma_att_deg": tlm.get("SIGMA_ATT_DEG"),
               "control_err_arcsec": (tlm.get("ATT_ERROR_DEG") or 0.0) * 3600.0,
               "pointing_err_arcsec": fast[2] * ARCSEC,
               "sun_err_deg": math.degrees(math.acos(max(-1.0, min(1.0, -(dcm_bi @ np.asarray(world.sun_eci))[1])))),
               "eclipse": not world.sunlit_fraction > 0,
               "wheel_rpm": [round(w * 60 / (2 * math.pi), 1) for w in wheel_rad_s],
               "mtq_counts": mtq, "h_wheels_mnms": tlm.get("H_WHEELS_MNMS"),
               "sensors": tlm.get("SENSORS_USED")}
        self.slow.append(row)
        self._write(row)


def _window_metrics(rec: MissionRecorder, w: dict) -> dict:
    lo, hi = w["start_s"] + w["approach_s"], w["end_s"]
    fast = [r for r in rec.fast if lo <= r[0] < hi and not math.isnan(r[2])]
    slow = [r for r in rec.slow if lo <= r["t_s"] < hi and r["knowledge_err_arcsec"] is not None]
    if not fast:
        return {"mode": w["mode"], "start_s": lo, "end_s": hi, "samples": 0}
    err = np.array([r[2] for r in fast]) * ARCSEC
    rate = np.array([r[3] for r in fast]) * ARCSEC
    know = np.array([r["knowledge_err_arcsec"] for r in slow]) if slow else np.array([np.nan])
    in_mode = float(np.mean([MODES[int(r[1])] == w["mode"] for r in fast]))
    return {"mode": w["mode"], "start_s": lo, "end_s": hi, "samples": len(fast), "in_mode_fraction": round(in_mode, 3),
            "pointing_error_arcsec_p95": round(float(np.percentile(err, 95)), 2),
            "pointing_error_arcsec_max": round(float(err.max()), 2),
            "stability_arcsec_s_p95": round(float(np.percentile(rate, 95)), 3),
            "knowledge_error_arcsec_p95": round(float(np.nanpercentile(know, 95)), 2)}


def _mode_timeline(app, end_s: float) -> list[dict]:
    hist = [(0.0, "SAFE", "boot")] + list(app.modes.history)
    out = []
    for i, (t, mode, reason) in enumerate(hist):
        stop = hist[i + 1][0] if i + 1 < len(hist) else end_s
        if stop > t:
            out.append({"mode": mode, "start_s": round(t, 3), "end_s": round(stop, 3), "reason": reason})
    return out


def run(scn: Scenario, out: Path, interface: str | None, channel: str | None, progress,
        mavlink: tuple[str, bytes] | None = None, setup=None, realtime: bool = False, speed: float = 1.0,
        busy_wait: bool = False, bus_log: str = "gz") -> dict:
    """``bus_log``: gz, text or none (bus/buslog.py). ``realtime``: SYNC paced by the wall clock at ``speed`` (bus/clock.py), else lockstep. ``mavlink``: (endpoint, signing key) to expose the ground link (flightsw/tmtc) during the run,
    as the last node of the flight host. ``setup(system, app)`` may alter the composed run before it
    starts (fault injection) and return a per-tick hook."""
    from bus.catalogue import default_catalogue
    nodes, app = build_flight(default_catalogue(), scn)
    link = None
    if mavlink is not None:
        from flightsw.tmtc.link import MavlinkLink
        link = MavlinkLink(app, mavlink[0], mavlink[1])
        nodes.append(link)
    system = PlantSystem(scn, interface, channel, log_path=buslog.log_path(out, bus_log), flight_nodes=nodes)
    rec = MissionRecorder(system, app, scn.tick_s, telemetry=out / "telemetry.csv")
    if link is not None:
        link.host = system.fsw
    hook = setup(system, app) if setup is not None else None
    on_tick = rec.on_tick if hook is None else (lambda tick: (rec.on_tick(tick), hook(tick)))
    try:
        system.run(on_tick=on_tick, progress=progress, realtime=realtime, speed=speed, busy_wait=busy_wait)
    finally:
        rec.close()
        if link is not None:
            link.close()
    end_s = scn.n_ticks * scn.tick_s
    safe_end = next((t for t, mode, _ in app.modes.history if mode != "SAFE"), None)
    detumble = None
    if safe_end is not None:
        detumble = 0.0
        for t, _m, _e, _r, rate_bo, _sun, _c in reversed([r for r in rec.fast if r[0] < safe_end]):
            if math.degrees(rate_bo) >= DETUMBLED_DEG_S:
                detumble = round(t + scn.params("spacecraft").step_s, 3)
                break
    nominal_fine = [r["sun_err_deg"] for r in rec.slow if r["mode"] == NOMINAL and r["submode"] == "FINE"
                    and not r["eclipse"]]
    nominal_know = [r["knowledge_err_arcsec"] for r in rec.slow
                    if r["mode"] == NOMINAL and r["knowledge_err_arcsec"] is not None]
    sunlit_on = sum(scn.params("spacecraft").step_s for r in rec.fast
                    if MODES[int(r[1])] == NOMINAL and r[5] and r[6])
    windows = [_window_metrics(rec, w) for w in scn.windows]
    plots.mission(out, rec, _mode_timeline(app, end_s), windows)
    return {
        "scenario": scn.name, "seed": scn["scenario"]["seed"], "simulated_s": end_s,
        "firmware": scn["wheel"]["firmware"], "mode_timeline": _mode_timeline(app, end_s),
        "detumble_time_s": detumble,
        "windows": windows,
        "sun_tracking_error_deg_p95": round(float(np.percentile(nominal_fine, 95)), 3) if nominal_fine else None,
        "knowledge_error_arcsec_p95_nominal": (round(float(np.percentile(nominal_know, 95)), 1)
                                               if nominal_know else None),
        "torquer_on_time_in_sunlight_s": round(sunlit_on, 3),
        "wheel_speed_rpm_max": round(rec.wheel_max_rpm, 1),
        "disturbances": system.spacecraft.active_disturbances(),
        "bus_load_pct": round(system.recorder.load.load_pct(end_s), 3),
        "frames": system.recorder.frames, "frames_rejected": total_rejects(system.rejects()),
        "events": [{"t_s": e.t_s, "name": e.name, "severity": e.severity, "text": e.text} for e in app.events],
        "rate_groups": app.scheduler.report(),
        "real_time_factor": round(end_s / system.wall_s, 1), "wall_s": system.wall_s,
        **({"mavlink": link.report()} if link is not None else {}),
        **({"realtime": system.realtime} if realtime else {}),
    }
