"""The mission run behind `adcs sim` (kind mission): flight software against the plant in lockstep,
and the figures a pointing engineer asks for, measured against plant truth.

Definitions (summary.json):
    mode_timeline              the flight mode history: {mode, start_s, end_s}
    detumble_time_s            first time after which the true |w_BO| stays below 0.5 deg/s until
                               SAFE (B-dot) ends; the sun-acquisition slew that follows is faster
                               on purpose (2 deg/s)
    windows                    one entry per scenario window: the pass after its approach slew,
                               [start_s + approach_s, end_s), sampled at every dynamics step (20 Hz)
                               against the continuous reference of the window's mode at that step,
                               ``app.reference_at(t, mode)``: q_TI (J2000 -> target) and w_TI (rad/s,
                               target axes) from the onboard orbit and sun models (t is both the
                               plant's and the onboard time, tick * TICK_S):
      pointing_error_arcsec_p95 / _max   pointing error = the 3-axis rotation angle of
                               q_BI (x) q_TI^-1, true attitude against the reference attitude
      stability_arcsec_s_p95 / _max      stability = |w_BI - A_BT w_TI|: the true body rate minus
                               the reference rate brought into body axes (A_BT = A(q_BI) A(q_TI)^T),
                               i.e. the rate of the pointing error
      knowledge_error_arcsec_p95         knowledge error = the rotation angle between the flight's
                               estimate at that step (``MissionRecorder._estimate_at``: the latest
                               1 Hz Q_EST propagated from its epoch with W_EST) and q_BI
      samples, in_mode_fraction          rows in the window, and the fraction the flight spent in
                               the window's mode
                               The thesis requires, while imaging, pointing error < 70 arcsec and
                               stability < 7 arcsec/s; its excerpt defines neither metric: these
                               are our definitions (tests/tools/test_mission_run.py checks them
                               on analytic cases, tests/integration/test_mission.py recomputes a
                               run's figures from truth.csv).
    sun_tracking_error_deg_p95 angle between the true -Y axis and the Sun, in NOMINAL fine tracking
    knowledge_error_arcsec_p95_nominal   EKF attitude against the truth at the 1 Hz cycles, NOMINAL
    torquer_on_time_in_sunlight_s   time any coil conducted while the plant was sunlit, in NOMINAL
    orbit_knowledge_error_m_max      the OBC's orbit (SGP4 from its uploaded TLE, [onboard_tle]) against
                               the truth's, |r_OBC - r_true| every ORBIT_SAMPLE_S over the run, m
    orbit_reference_error_arcsec_max the angle between those two positions at the Earth's centre: the
                               error of the onboard nadir (ORC) and ground-target directions that
                               the window figures cannot see (they judge against the onboard reference)
    rate_groups                per flight rate group (flightsw/scheduler.py): runs, and slips in simulated
                               time (releases not finished by their deadline tick: 0 unless SYNC ticks were
                               missed); in real time only (``realtime``), also wall_slips and max_run_ms,
                               the wall clock's figures, which a lockstep run cannot give meaning to

truth.csv (next to summary.json): one row per dynamics step inside the windows (the rows the window
figures are computed from, at full float precision, so recomputing them gives summary.json's values):
    t_s                        simulation time, s
    window                     index of the window in summary.json's ``windows`` (scenario order)
    q_true_1..4                true attitude q_BI
    w_true_x/y/z               true body rate w_BI, rad/s, body axes
    q_target_1..4              reference attitude q_TI (the attitude the body should have)
    w_target_x/y/z             reference rate A_BT w_TI, rad/s, in *body* axes (so stability is
                               |w_true - w_target|)
    q_est_1..4                 the flight's estimate of q_BI at t_s (nan before the EKF starts)
    Quaternions: scalar last [x, y, z, w], J2000 -> body, A(q) maps J2000 components to body
    components (flightsw/adcs/quaternion.py owns the convention); q and -q are the same attitude.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bus import buslog
from bus.contract import TICK_S
from bus.receiver import total_rejects
from flightsw.adcs import quaternion as quat
from flightsw.adcs.app import CYCLE_PHASE, PERIOD_TICKS
from flightsw.adcs.modes import MODES, NOMINAL
from tools.analysis import plots
from tools.composition.flight_system import build_flight
from tools.composition.mission_engine import mission_system
from tools.composition.wheel_firmware import board_report
from tools.composition.plant_system import PlantSystem
from tools.scenario import Scenario

ARCSEC = 180.0 / math.pi * 3600.0
DETUMBLED_DEG_S = 0.5


def _angle(q1, q2) -> float:
    """The rotation angle (rad, [0, pi]) between two attitudes q1 and q2 (the angle of q2 (x) q1^-1)."""
    return quat.angle_rad_f(quat.error_f(quat.as_floats(q1), quat.as_floats(q2)))


def pointing_error_rad(q_true, q_target) -> float:
    """Pointing error (rad): the 3-axis rotation angle between the true and the target attitude."""
    return _angle(q_target, q_true)


def knowledge_error_rad(q_est, q_true) -> float:
    """Knowledge error (rad): the rotation angle between the estimated and the true attitude."""
    return _angle(q_est, q_true)


def target_rate_body(q_true, q_target, w_ti_t) -> np.ndarray:
    """The target rate w_TI (rad/s) given in target axes, brought into body axes: A_BT w_TI, with
    A_BT = A(q_BI) A(q_TI)^T the DCM of the error quaternion q_BI (x) q_TI^-1.  (The product stays
    numpy's, so truth.csv keeps its bits: OpenBLAS rounds it with fused multiply-adds.)"""
    a_bt = np.array(quat.to_dcm_f(quat.error_f(quat.as_floats(q_target), quat.as_floats(q_true)))).reshape(3, 3)
    return a_bt @ np.asarray(w_ti_t, dtype=float)


def stability_rad_s(w_true, w_target_body) -> float:
    """Stability (rad/s): |w_BI - A_BT w_TI|, the body's rate relative to the target frame (both in
    body axes), which is the rate of the pointing error."""
    a0, a1, a2 = quat.as_floats(w_true)
    b0, b1, b2 = quat.as_floats(w_target_body)
    return quat.norm_f((a0 - b0, a1 - b1, a2 - b2))


def window_figures(pointing_rad, stability_rad_per_s, knowledge_rad) -> dict:
    """summary.json's window figures from per-sample values: pointing error p95 / max (arcsec,
    0.01), stability p95 / max (arcsec/s, 0.001), knowledge error p95 (arcsec, 0.01; samples
    without an estimate, nan, left out; nan if none has one). p95: numpy's linear percentile."""
    err = np.asarray(pointing_rad, dtype=float) * ARCSEC
    rate = np.asarray(stability_rad_per_s, dtype=float) * ARCSEC
    know = np.asarray(knowledge_rad, dtype=float) * ARCSEC
    know = know[~np.isnan(know)]
    return {"pointing_error_arcsec_p95": round(float(np.percentile(err, 95)), 2),
            "pointing_error_arcsec_max": round(float(err.max()), 2),
            "stability_arcsec_s_p95": round(float(np.percentile(rate, 95)), 3),
            "stability_arcsec_s_max": round(float(rate.max()), 3),
            "knowledge_error_arcsec_p95": round(float(np.percentile(know, 95)), 2) if know.size else math.nan}


TRUTH_COLUMNS = ("t_s", "window", "q_true_1", "q_true_2", "q_true_3", "q_true_4",
                 "w_true_x", "w_true_y", "w_true_z", "q_target_1", "q_target_2", "q_target_3", "q_target_4",
                 "w_target_x", "w_target_y", "w_target_z", "q_est_1", "q_est_2", "q_est_3", "q_est_4")


class MissionRecorder:
    """Samples truth and flight telemetry during the run (tools may look at both sides)."""

    def __init__(self, system: PlantSystem, app, telemetry: Path | None = None,
                 windows: Sequence[dict] = (), truth: Path | None = None) -> None:
        """``telemetry``: CSV file that gets each ADCS-cycle row as it is taken (flushed, so an
        interrupted run leaves every row up to the interruption). ``windows``: the scenario's
        windows, whose passes (after the approach) are measured against ``app.reference_at``;
        ``truth``: the CSV file of those rows (truth.csv, module docstring)."""
        self.s, self.app = system, app
        self.step_ticks = system.spacecraft.step_ticks
        # every dynamics step: t, mode, pointing err, rate err (rad, rad/s; in a window's pass against
        # the continuous reference, elsewhere against the 1 Hz target telemetry, for the plots only),
        # rate_bo, sunlit, coils
        self.fast: list[tuple] = []
        self.slow: list[dict] = []        # every ADCS cycle
        # every dynamics step in a window's pass: window index, t, mode id, pointing (rad),
        # stability (rad/s), knowledge (rad, nan without an estimate)
        self.window_rows: list[tuple[int, float, int, float, float, float]] = []
        self._passes = [(w["start_s"] + w["approach_s"], w["end_s"], w["mode"]) for w in windows]
        self._truth_file = open(truth, "w", newline="") if truth is not None else None
        self._truth_csv = csv.writer(self._truth_file) if self._truth_file is not None else None
        if self._truth_csv is not None:
            self._truth_csv.writerow(TRUTH_COLUMNS)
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
        if self._truth_file is not None:
            self._truth_file.close()
            self._truth_file = self._truth_csv = None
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

    def _estimate_at(self, t: float) -> tuple[float, ...] | None:
        """The flight's estimate of q_BI at time ``t`` s: the latest Q_EST propagated from its own
        epoch (``app.estimate_time_s``, the last fused sample) to ``t`` with W_EST (rad/s, body
        axes); None before the EKF has an estimate."""
        tlm = self.app.tlm
        q, w, t_est = tlm.get("Q_EST"), tlm.get("W_EST"), self.app.estimate_time_s
        if not isinstance(q, list) or not isinstance(w, list) or t_est is None:
            return None
        return quat.propagate_f(q, w, t - t_est)

    def _pass_row(self, k: int, t: float, q_bi, w_bi) -> tuple[float, float]:
        """Window ``k``'s figures at time ``t`` against the continuous reference of its mode, kept in
        ``window_rows`` and written to truth.csv; returns (pointing error rad, stability rad/s)."""
        ref = self.app.reference_at(t, self._passes[k][2])
        q_t = np.asarray(ref.q_ti, dtype=float)
        w_t = target_rate_body(q_bi, q_t, ref.w_ti_t)
        q_est = self._estimate_at(t)
        err, rate = pointing_error_rad(q_bi, q_t), stability_rad_s(w_bi, w_t)
        know = knowledge_error_rad(q_est, q_bi) if q_est is not None else math.nan
        self.window_rows.append((k, t, int(self.app.tlm.get("MODE", 0)), err, rate, know))
        if self._truth_csv is not None:
            est = q_est if q_est is not None else (math.nan,) * 4
            self._truth_csv.writerow([repr(float(t)), k, *(repr(float(x)) for v in (q_bi, w_bi, q_t, w_t, est)
                                                          for x in v)])
        return err, rate

    def _fast_row(self, t: float, q_bi, w_bi, world, rate_bo: float, coils: bool) -> tuple:
        tlm = self.app.tlm
        err = rate_err = float("nan")
        q_t, w_t = tlm.get("Q_TARGET"), tlm.get("W_TARGET")
        k = next((i for i, (lo, hi, _m) in enumerate(self._passes) if lo <= t < hi), None)
        if k is not None:
            err, rate_err = self._pass_row(k, t, q_bi, w_bi)
        elif isinstance(q_t, list) and isinstance(w_t, list):
            q_now = quat.propagate_f(q_t, w_t, t - self._cycle_t)
            err = pointing_error_rad(q_bi, q_now)
            rate_err = stability_rad_s(w_bi, target_rate_body(q_bi, q_now, w_t))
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
               "knowledge_err_arcsec": (knowledge_error_rad(q_est, q_bi) * ARCSEC
                                        if (q_est := self._estimate_at(t)) is not None else None),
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


ORBIT_SAMPLE_S = 10.0      # the orbit-knowledge figures' sampling (the errors change on the orbit time scale)


def orbit_knowledge_figures(onboard_orbit, world, end_s: float) -> dict:
    """``orbit_knowledge_error_m_max`` and ``orbit_reference_error_arcsec_max`` (module docstring):
    the onboard orbit's ECI position (``onboard_orbit.eci(t)``) against the truth's (``world.snapshot(t)``)
    at t = 0, ORBIT_SAMPLE_S, ... up to ``end_s``; m to 0.1, arcsec to 0.01."""
    err_m = ang = 0.0
    for t in np.arange(0.0, end_s + 1e-9, ORBIT_SAMPLE_S):
        r_obc = np.asarray(onboard_orbit.eci(float(t))[0], dtype=float)
        r_true = np.asarray(world.snapshot(float(t)).r_eci_m, dtype=float)
        err_m = max(err_m, float(np.linalg.norm(r_obc - r_true)))
        ang = max(ang, math.atan2(float(np.linalg.norm(np.cross(r_obc, r_true))), float(r_obc @ r_true)))
    return {"orbit_knowledge_error_m_max": round(err_m, 1), "orbit_reference_error_arcsec_max": round(ang * ARCSEC, 2)}


def _window_metrics(rec: MissionRecorder, k: int, w: dict) -> dict:
    """Window ``k``'s summary entry from the recorder's rows of its pass (module docstring)."""
    lo, hi = w["start_s"] + w["approach_s"], w["end_s"]
    rows = [r for r in rec.window_rows if r[0] == k]
    if not rows:
        return {"mode": w["mode"], "start_s": lo, "end_s": hi, "samples": 0}
    in_mode = float(np.mean([MODES[r[2]] == w["mode"] for r in rows]))
    return {"mode": w["mode"], "start_s": lo, "end_s": hi, "samples": len(rows), "in_mode_fraction": round(in_mode, 3),
            **window_figures([r[3] for r in rows], [r[4] for r in rows], [r[5] for r in rows])}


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
        busy_wait: bool = False, bus_log: str = "gz", plots_too: bool = True) -> dict:
    """``bus_log``: gz, text or none (bus/buslog.py). ``realtime``: SYNC paced by the wall clock at ``speed`` (bus/clock.py), else lockstep. ``mavlink``: (endpoint, signing key) to expose the ground link (flightsw/tmtc) during the run,
    as the last node of the flight host. ``setup(system, app)`` may alter the composed run before it
    starts (fault injection) and return a per-tick hook. ``plots_too``: the mission's PNGs (a campaign's
    runs that nobody looks at skip them: they cost as much as a short run's simulation)."""
    from bus.catalogue import default_catalogue
    nodes, app = build_flight(default_catalogue(), scn)
    link = None
    if mavlink is not None:
        from flightsw.tmtc.link import MavlinkLink
        link = MavlinkLink(app, mavlink[0], mavlink[1])
        nodes.append(link)
    system = mission_system(scn, interface, channel, buslog.log_path(out, bus_log), nodes, realtime,
                            python_can_only=link is not None or setup is not None)
    rec = MissionRecorder(system, app, telemetry=out / "telemetry.csv", windows=scn.windows,
                          truth=out / "truth.csv")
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
    end_s = scn.n_ticks * TICK_S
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
    windows = [_window_metrics(rec, k, w) for k, w in enumerate(scn.windows)]
    model = system.bus_model()
    if plots_too:
        plots.mission(out, rec, _mode_timeline(app, end_s), windows)
    return {
        "scenario": scn.name, "seed": scn["scenario"]["seed"], "simulated_s": end_s,
        "firmware": scn["wheel"]["firmware"], "engine": system.engine_name,
        "mode_timeline": _mode_timeline(app, end_s),
        "detumble_time_s": detumble,
        "windows": windows,
        "sun_tracking_error_deg_p95": round(float(np.percentile(nominal_fine, 95)), 3) if nominal_fine else None,
        "knowledge_error_arcsec_p95_nominal": (round(float(np.percentile(nominal_know, 95)), 1)
                                               if nominal_know else None),
        "torquer_on_time_in_sunlight_s": round(sunlit_on, 3),
        **orbit_knowledge_figures(app.orbit, system.spacecraft.world, end_s),
        "wheel_speed_rpm_max": round(rec.wheel_max_rpm, 1),
        "disturbances": system.spacecraft.active_disturbances(),
        # the arbitration model's load (actual stuffing) when the bus models it, else worst-case stuffing
        "bus_load_pct": model["bus_load_pct"] if model else round(system.recorder.load.load_pct(end_s), 3),
        "bus_load_worst_case_pct": round(system.recorder.load.load_pct(end_s), 3),
        **({"bus_model": model} if model else {}),
        "frames": system.recorder.frames, "frames_rejected": total_rejects(system.rejects()),
        **board_report(system.fsw.nodes),
        "events": [{"t_s": e.t_s, "name": e.name, "severity": e.severity, "text": e.text} for e in app.events],
        "rate_groups": app.scheduler.report(wall_clock=realtime),      # flightsw/scheduler.py: wall figures in real time only
        "real_time_factor": round(end_s / system.wall_s, 1), "wall_s": system.wall_s,
        **({"mavlink": link.report()} if link is not None else {}),
        **({"realtime": system.realtime} if realtime else {}),
    }
