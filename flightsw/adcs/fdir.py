"""Fault detection, isolation and recovery: each fault has a detector, an event and a response.

    fault                     detected when                                   response
    sensor invalid or stale   no valid sample for STALE_S (the caller's       exclude the sensor from
                              ``sensor_ok``)                                  estimation; restore when
                                                                              valid again
    sensor frozen             FROZEN_SAMPLES valid samples in a row with      exclude it; restore when its
                              identical raw fields (drivers' ``repeats``)     output moves again
    node silent               no heartbeat for HB_TIMEOUT_S (the caller's     wheel controller or torquer:
                              ``silent_nodes``)                               SAFE; sensor: exclude it
    wheel saturated           |speed| > wheel_saturation_rpm                  request momentum dumping
                                                                              (executed in eclipse)
    wheel over limit          |speed| > wheel_limit_rpm                       SAFE
    wheel friction high       |friction estimate| > friction_limit_nm        event (the loop still tracks;
                              (flightsw/adcs/wheel_health.py)                 ground decides)
    wheel seized              |friction estimate| > seized_nm                 SAFE, latched until
                                                                              CLEAR_FAULTS
    estimator diverged        the EKF reports unhealthy                       re-initialise; SAFE if it
                                                                              diverges again within
                                                                              diverge_window_s
    authentication failed     forged-looking refusals of secured frames grew  event (AUTH_FAILED), once
                              (flightsw/drivers/link_monitor.py ``check_links``) per episode
    stream backed off         a secured stream's MAC bucket ran empty         event (AUTH_BACKOFF): a
                              (brute force, bus/secoc.py)                     forger at work
    secured stream lost       no authentic frame of it for 1 s                event (STREAM_LOST), STREAM_BACK
                                                                              when authentic again
    wheel without command     RW_TLM STATUS: command timeout, idle            event (WHEEL_CMD_LOST),
                                                                              WHEEL_CMD_BACK
Each detection and each recovery is an event (flightsw/component.py), declared in ``FDIR_EVENTS``
(the ADCS application declares them with its own): a new fault is a detector in ``Fdir.check``, its
EventType here and a row in the table above. ``FaultState`` is what the ADCS stages read to act.
The link checks (the last four) only report: a wheel without command already idles on its own, and
the ground decides what a forger calls for.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from flightsw.component import EventType
from flightsw.drivers.link_monitor import STREAM_LOST_S, LinkReport

SENSORS = ("MAG", "CSS", "FSS", "STR")
ACTUATOR_NODES = ("RWC_X", "RWC_Y", "RWC_Z", "MTQ")
LINK_EVENTS = (           # the link checks' events (``check_links``), declared by the application
    EventType("AUTH_FAILED", "WARNING", "{n} secured frames refused as forged, corrupted or replayed "
              "({total} so far)"),
    EventType("AUTH_BACKOFF", "ERROR", "{frame}: repeated MAC failures, its verification backed off "
              "(brute force?)"),
    EventType("STREAM_LOST", "WARNING", "{frame}: no authentic frame for {s} s"),
    EventType("STREAM_BACK", "INFO", "{frame}: authentic frames again ({lost} lost so far, {out_of_step} "
              "refused out of step)"),
    EventType("WHEEL_CMD_LOST", "WARNING", "wheel {axis}: no valid command for 1 s, controller idle"),
    EventType("WHEEL_CMD_BACK", "INFO", "wheel {axis}: commanded again"),
)

FDIR_EVENTS = (
    EventType("SENSOR_EXCLUDED", "WARNING", "sensor {sensor} excluded: invalid or stale"),
    EventType("SENSOR_FROZEN", "WARNING", "sensor {sensor} excluded: output frozen"),
    EventType("SENSOR_RESTORED", "INFO", "sensor {sensor} restored"),
    EventType("NODE_SILENT", "WARNING", "node {node} silent: no heartbeat"),
    EventType("NODE_BACK", "INFO", "node {node} heartbeat back"),
    EventType("WHEEL_SATURATED", "WARNING", "wheel {axis} at {rpm} rpm: momentum dumping requested"),
    EventType("WHEEL_OVER_LIMIT", "ERROR", "wheel {axis} at {rpm} rpm over its limit"),
    EventType("WHEEL_FRICTION_HIGH", "WARNING", "wheel {axis} friction {mnm} mN m"),
    EventType("WHEEL_SEIZED", "ERROR", "wheel {axis} seized ({mnm} mN m against it)"),
    EventType("DUMP_DONE", "INFO", "momentum dumped, wheels at {rpm} rpm"),
    EventType("ESTIMATOR_DIVERGED", "ERROR", "estimator diverged: {action}"),
    EventType("FAULTS_CLEARED", "INFO", "faults cleared by command"),
    EventType("TORQUER_COIL_OPEN", "WARNING", "torquer coil {axis} open: magnetic control on the others"),
) + LINK_EVENTS


@dataclass
class FaultState:
    excluded: set[str] = field(default_factory=set)        # sensors left out of estimation
    silent: set[str] = field(default_factory=set)          # nodes without heartbeat
    dump_requested: bool = False
    safe_reason: str | None = None                         # set: the mode manager goes to SAFE
    reinitialise: bool = False
    open_coils: set[str] = field(default_factory=set)      # torquer coils reported open
    high_friction: set[str] = field(default_factory=set)   # wheels reported with raised friction
    seized: set[str] = field(default_factory=set)          # wheels reported seized (latched)
    first_detect_s: dict[str, float] = field(default_factory=dict)   # fault -> first detection time


@dataclass(frozen=True)
class FdirLimits:
    """The detectors' thresholds: wheel speeds in rpm, friction estimates in N m, the window in s
    within which a second estimator divergence means SAFE. The ADCS takes them from its parameters
    (flightsw/adcs/stages/mode.py), so a ground PARAM_SET moves them at the next cycle."""
    wheel_saturation_rpm: float
    wheel_limit_rpm: float
    friction_limit_nm: float
    seized_nm: float
    diverge_window_s: float


class Fdir:
    def __init__(self, emit, limits: FdirLimits) -> None:
        self.emit = emit
        self.limits = limits
        self.state = FaultState()
        self._last_divergence: float | None = None
        self._estimator_safe = False
        self._link = LinkReport()          # the link checks' last report (check_links)
        self._link_quiet = True
        self._link_backing_off: set[str] = set()

    def _detect(self, t_s: float, fault: str) -> None:
        self.state.first_detect_s.setdefault(fault, t_s)

    def check(self, t_s: float, sensor_ok: dict[str, bool], silent_nodes: set[str],
              wheel_rpm: dict[str, float], estimator_healthy: bool,
              open_coils: tuple[bool, bool, bool] = (False, False, False), frozen: set[str] = frozenset(),
              wheel_friction_nm: dict[str, float] | None = None) -> FaultState:
        """Run every detector once (each ADCS cycle). ``safe_reason`` holds while its cause lasts."""
        s = self.state
        s.reinitialise = False
        safe: str | None = None
        for sensor, ok in sensor_ok.items():
            bad = not ok or sensor in silent_nodes or sensor in frozen
            if bad and sensor not in s.excluded:
                s.excluded.add(sensor)
                self._detect(t_s, f"sensor_{sensor}")
                if sensor in frozen and ok:
                    self.emit(t_s, "SENSOR_FROZEN", sensor=sensor)
                else:
                    self.emit(t_s, "SENSOR_EXCLUDED", sensor=sensor)
            elif not bad and sensor in s.excluded:
                s.excluded.discard(sensor)
                self.emit(t_s, "SENSOR_RESTORED", sensor=sensor)
        for node in sorted(silent_nodes - s.silent):
            self._detect(t_s, f"node_{node}")
            self.emit(t_s, "NODE_SILENT", node=node)
        for node in sorted(s.silent - silent_nodes):
            self.emit(t_s, "NODE_BACK", node=node)
        s.silent = set(silent_nodes)
        lost = sorted(s.silent & set(ACTUATOR_NODES))
        if lost:
            safe = f"node {lost[0]} silent"
        worst = max((abs(v), a) for a, v in wheel_rpm.items())
        if worst[0] > self.limits.wheel_limit_rpm:
            if "wheel_limit" not in s.first_detect_s or s.safe_reason is None:
                self.emit(t_s, "WHEEL_OVER_LIMIT", axis=worst[1], rpm=round(worst[0]))
            self._detect(t_s, "wheel_limit")
            safe = f"wheel {worst[1]} over limit"
        for axis, tf in sorted((wheel_friction_nm or {}).items()):
            if abs(tf) > self.limits.friction_limit_nm and axis not in s.high_friction:
                s.high_friction.add(axis)
                self._detect(t_s, f"friction_{axis}")
                self.emit(t_s, "WHEEL_FRICTION_HIGH", axis=axis, mnm=round(tf * 1e3, 2))
            if abs(tf) > self.limits.seized_nm and axis not in s.seized:
                s.seized.add(axis)
                self._detect(t_s, f"seized_{axis}")
                self.emit(t_s, "WHEEL_SEIZED", axis=axis, mnm=round(tf * 1e3, 2))
        if s.seized:
            safe = safe or f"wheel {sorted(s.seized)[0]} seized"
        if worst[0] > self.limits.wheel_saturation_rpm and not s.dump_requested:
            self._detect(t_s, "wheel_saturated")
            s.dump_requested = True
            self.emit(t_s, "WHEEL_SATURATED", axis=worst[1], rpm=round(worst[0]))
        elif s.dump_requested and worst[0] < 0.5 * self.limits.wheel_saturation_rpm:
            s.dump_requested = False
            self.emit(t_s, "DUMP_DONE", rpm=round(worst[0]))
        if not estimator_healthy:
            self._detect(t_s, "estimator")
            repeat = self._last_divergence is not None and t_s - self._last_divergence < self.limits.diverge_window_s
            self._last_divergence = t_s
            self.emit(t_s, "ESTIMATOR_DIVERGED", action="safe mode" if repeat else "re-initialise")
            s.reinitialise = True
            self._estimator_safe = self._estimator_safe or repeat
        elif self._estimator_safe and t_s - (self._last_divergence or 0.0) > self.limits.diverge_window_s:
            self._estimator_safe = False
        if self._estimator_safe:
            safe = safe or "estimator diverged twice"
        for axis, is_open in zip("XYZ", open_coils):
            if is_open and axis not in s.open_coils:
                s.open_coils.add(axis)
                self._detect(t_s, f"coil_{axis}")
                self.emit(t_s, "TORQUER_COIL_OPEN", axis=axis)
        s.safe_reason = safe
        return s

    def check_links(self, t_s: float, report) -> None:
        """The link checks on a flightsw/drivers/link_monitor.py ``LinkReport`` (once a second):
        events on each change (AUTH_FAILED and AUTH_BACKOFF once per episode: a check that saw none
        ends it); nothing the mode manager acts on."""
        last = self._link
        new_forged = report.forged - last.forged
        if new_forged > 0 and self._link_quiet:
            self._detect(t_s, "auth")
            self.emit(t_s, "AUTH_FAILED", n=new_forged, total=report.forged)
        self._link_quiet = new_forged <= 0
        backing_off = {f for f, n in report.backoffs.items() if n > last.backoffs.get(f, 0)}
        for frame in sorted(backing_off - self._link_backing_off):       # once per episode
            self._detect(t_s, f"auth_{frame}")
            self.emit(t_s, "AUTH_BACKOFF", frame=frame)
        self._link_backing_off = backing_off
        for frame in sorted(report.lost_streams - last.lost_streams):
            self._detect(t_s, f"stream_{frame}")
            self.emit(t_s, "STREAM_LOST", frame=frame, s=STREAM_LOST_S)
        for frame in sorted(last.lost_streams - report.lost_streams):
            self.emit(t_s, "STREAM_BACK", frame=frame, lost=report.stream_lost_frames.get(frame, 0),
                      out_of_step=report.out_of_step)
        for axis in sorted(report.wheels_without_command - last.wheels_without_command):
            self._detect(t_s, f"wheel_cmd_{axis}")
            self.emit(t_s, "WHEEL_CMD_LOST", axis=axis)
        for axis in sorted(last.wheels_without_command - report.wheels_without_command):
            self.emit(t_s, "WHEEL_CMD_BACK", axis=axis)
        self._link = report

    def clear(self, t_s: float) -> None:
        """Ground command: forget latched faults (the detectors re-raise what is still there)."""
        self.state = FaultState()
        self._last_divergence = None
        self._estimator_safe = False
        self.emit(t_s, "FAULTS_CLEARED")
