"""The ADCS application on the OBC: drivers -> estimator -> mode logic -> controllers -> drivers.

Runs as a bus node in the flight host, after the drivers (which keep the latest frames), as two
rate groups (flightsw/scheduler.py):

* ``adcs_1hz``, the estimator cycle, released at tick 190 of each 200-tick magnetic period (the
  magnetometer samples of the coil-free window, ticks 160 and 180, are in) and spread over the ticks
  up to 199 (``cycle``), its torquer commands leaving to act from the next period start.  Stages:
  1. inputs: every driver read once (``CycleInputs``), onboard orbit, field and sun at the cycle time;
  2. estimation: every valid sample since the last one fused (magnetometer coil-free samples, FSS
     else CSS, star-tracker solutions), each at its own sample time: the EKF is propagated to it with
     the known torque (coils' m x B, gravity gradient, the wheels' reaction from their measured
     momentum, flightsw/adcs/estimation/wheel_momentum.py) and updated there; beyond the known torque
     it estimates the residual magnetic dipole (its torque m x B follows the onboard field model as
     the field turns in body axes) and a slow free torque for the rest (drag, solar pressure); it is
     started by the q-method once two non-parallel vectors are available;
  3. FDIR checks, then the mode state machine (flightsw/adcs/modes.py);
  4. magnetic control by mode: SAFE B-dot (wheels held), momentum dumping only when the whole next
     torquer period is predicted in eclipse; a pointing mode's cycles without an estimate (from
     an FDIR re-initialisation until the EKF restarts) hold the wheels where they are, coils off;
  5. actuation and telemetry.
* ``adcs_10hz``, attitude control (``control_step``, ticks 18, 38, ...: its wheel torques leave with
  the next 100 ms RW_CMD): the attitude and rate propagated from the last estimate by the conserved
  momentum (flightsw/adcs/estimation/momentum_propagator.py), the mode's reference at that instant
  (``reference_at``), quaternion feedback, the wheels cancelling the known and estimated external
  torque (CTRL_DIST_FF) instead of the attitude lagging until the PD term balances it.  NOMINAL
  tracks the Sun, IMAGING flies the forward-motion compensated nadir, TARGET a ground point; in
  IMAGING and TARGET the slew rate is kept within what the star tracker follows (APPR_RATE_DEG_S),
  so the estimate stays fine through the approach.
  With CTRL_FAST = 0 control runs in the 1 Hz cycle instead (the earlier design, kept for comparison).

Parameters, telemetry, events and commands are declared below (F Prime style, flightsw/component.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.control import reference as ref
from flightsw.adcs.control.attitude_control import AttitudeControlParams, QuaternionFeedback
from bus.contract import MAGNETIC_PERIOD_TICKS, MAX_ON_COUNTS, TICK_S, WHEEL_COMMAND_TICKS
from flightsw.adcs.control.bdot import BdotController, BdotParams
from flightsw.adcs.control.momentum_dump import MomentumDumpParams, dump_dipole
from flightsw.adcs.estimation.ekf import Ekf, EkfParams, VectorMeasurement
from flightsw.adcs.estimation.momentum_propagator import MomentumPropagator
from flightsw.adcs.estimation.wheel_momentum import WheelMomentumHistory
from flightsw.adcs.estimation.triad import q_method
from flightsw.adcs.fdir import LINK_EVENTS, Fdir
from flightsw.adcs.wheel_health import ROTOR_INERTIA_KG_M2 as WHEEL_IW, WheelFrictionEstimator
from flightsw.adcs.modes import IMAGING, MODE_IDS, MODES, SAFE, TARGET, ModeInputs, ModeManager, Window
from flightsw.adcs.onboard.field import OnboardField
from flightsw.adcs.onboard.gravity_gradient import gravity_gradient_torque
from flightsw.adcs.onboard.orbit import OnboardOrbit
from flightsw.adcs.onboard.sun import OnboardSun
from flightsw.adcs.telemetry import DERIVED_CHANNELS, AdcsTelemetry
from flightsw.component import Arg, Channel, CommandRefused, CommandType, Component, EventType, Param
from flightsw.mtq.on_time import OnTimeParams, dipole_to_on_times, effective_dipole
from flightsw.scheduler import Scheduler

DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0
PERIOD_TICKS = MAGNETIC_PERIOD_TICKS     # 1 s magnetic control period (bus/contract.py)
CYCLE_PHASE = 190             # after the coil-free magnetometer sample of tick 180 has arrived
CYCLE_DEADLINE = PERIOD_TICKS - 1        # its commands must be set when the drivers send them (tick 199)
CONTROL_TICKS = WHEEL_COMMAND_TICKS      # attitude control once per wheel command (100 ms)
CONTROL_PHASE = CONTROL_TICKS - 2        # a tick before the wheel driver sends RW_CMD
WHEEL_TORQUE_MAX_NM = 5e-3    # the wheel torque commanded at most (docs/reference.md: 5 mN m)
DIVERGE_WINDOW_S = 300.0      # two estimator divergences within this long send the ADCS to SAFE
SENSOR_DRIVERS = (("mag", "MAG"), ("css", "CSS"), ("fss", "FSS"), ("str", "STR"))
AXES = ("X", "Y", "Z")


@dataclass
class AdcsConfig:
    """What the ADCS is built with (uploaded, not tunable in flight): orbit elements, mass
    properties, the torquer data sheet and the schedule of pointing windows."""
    tle_line1: str
    tle_line2: str
    epoch_utc: object = None
    inertia_kgm2: tuple[float, float, float] = (0.40, 0.45, 0.30)
    max_dipole_am2: float = 2.0
    windows: tuple[Window, ...] = ()


class AdcsApp(AdcsTelemetry, Component):
    PARAMS = (
        Param("CTRL_WN", 0.15, 0.01, 1.0, "attitude loop natural frequency, rad/s"),
        Param("CTRL_ZETA", 0.8, 0.3, 2.0, "attitude loop damping ratio"),
        Param("CTRL_MAX_RATE_DEG_S", 2.0, 0.1, 5.0, "slew-rate limit, deg/s"),
        Param("BDOT_GAIN", 1.324e-3, 0.0, 0.1, "B-dot gain, N m s (Avanzini & Giulietti guide)"),
        Param("DUMP_GAIN", 1e-3, 0.0, 0.1, "cross-product dumping gain, 1/s"),
        Param("DUMP_START_MNMS", 20.0, 0.0, 60.0, "wheel momentum above which eclipse dumping starts, mNms"),
        Param("DUMP_STOP_MNMS", 5.0, 0.0, 60.0, "wheel momentum below which dumping stops, mNms"),
        Param("ECLIPSE_MARGIN_DEG", 0.5, 0.0, 5.0, "dumping waits until the Sun is this far behind the limb "
              "(about 8 s per 0.5 deg): no coil current in the penumbra"),
        Param("DETUMBLE_RATE_DEG_S", 0.5, 0.05, 5.0, "detumbled below this |w_BO|, deg/s"),
        Param("DETUMBLE_HOLD_S", 120.0, 0.0, 3600.0, "for this long"),
        Param("CONVERGED_SIGMA_DEG", 3.0, 0.01, 30.0, "estimator converged below this attitude sigma"),
        Param("FINE_ENTRY_DEG", 5.0, 0.1, 45.0, "coarse -> fine sun tracking below this error"),
        Param("FINE_EXIT_DEG", 10.0, 0.1, 90.0, "fine -> coarse above this error"),
        Param("STR_SIGMA_DEG", 0.02, 0.001, 1.0, "star vector sigma per axis: the tracker's 0.02 deg centroid "
              "error (seed); the three vectors of a solution are independent, their roll follows from geometry"),
        Param("FUSE_ALL_SAMPLES", 1, 0, 1, "fuse every sample of a cycle at its own time (0: only the latest "
              "of each sensor)"),
        Param("KNOWN_GG", 1, 0, 1, "gravity-gradient torque in the estimator's known torque"),
        Param("CTRL_FAST", 1, 0, 1, "1: attitude control at 10 Hz in its own rate group, the rate propagated "
              "from momentum between estimates; 0: in the 1 Hz estimator cycle"),
        Param("CTRL_DIST_FF", 1, 0, 1, "1: the wheels cancel the known and estimated external torque "
              "(the EKF's dipole and torque states), 0: the PD term balances it with an attitude offset"),
        Param("CTRL_FF_LEAD_S", 1.0, 0.0, 5.0, "the tracking feed-forward takes the reference acceleration this "
              "far ahead (never past the window): the wheels' torque mode lags the command by 0.97 s (the "
              "speed loop's ramp lag, flightsw/wheel/speed_loop.py); seed 1, imaging / target pointing p95: "
              "115 / 70 arcsec at 0 s, 96 / 49 at 1 s, 83 / 84 at 2 s"),
        Param("APPR_RATE_DEG_S", 0.8, 0.1, 5.0, "slew-rate limit in IMAGING and TARGET: 80 % of the star "
              "tracker's 1 deg/s smear limit, so it keeps its solution through the approach"),
        Param("WHEEL_TLM_LAG_S", 0.0975, 0.0, 0.5, "lag of the wheels' filtered speed telemetry behind the "
              "rotor (95 % recursive average at 5 ms: 19 ticks, plus half a tick)"),
        Param("EKF_RATE_NOISE", 1e-5, 1e-8, 1e-2, "EKF rate random walk, rad/s/sqrt(s) (unmodelled torque / J)"),
        Param("EKF_RATE_NOISE_POINTING", 1e-7, 1e-8, 1e-2,
              "the same in IMAGING and TARGET, where the wheels move slowly, the torquers are off and the "
              "dipole and torque states carry the external torque"),
        Param("EKF_J_NOISE", 1e-6, 0.0, 1e-3, "random walk of the EKF's inertia states, 1/sqrt(s) (0: none): "
              "the relative error of each principal moment of the mass model, learnt in every slew, so a body a "
              "few per cent off the model neither lags nor diverges in quiet pointing's low rate noise"),
        Param("EKF_TORQUE_NOISE", 2e-9, 0.0, 1e-5, "random walk of the EKF's unmodelled-torque states, N m/sqrt(s) "
              "(0: no torque states): what the dipole states do not explain (drag, solar pressure: 1e-7 N m, "
              "changing with the attitude over minutes)"),
        Param("EKF_DIPOLE_NOISE", 1e-6, 0.0, 1e-2, "random walk of the EKF's residual-dipole states, A m^2/sqrt(s) "
              "(0: none; a constant dipole, 3e-5 A m^2 of drift allowed per 1000 s); their torque m x B "
              "follows the onboard field model in body axes"),
        Param("USE_MAG", 1, 0, 1, "magnetometer in estimation"),
        Param("USE_CSS", 1, 0, 1, "coarse sun sensor in estimation"),
        Param("USE_FSS", 1, 0, 1, "fine sun sensor in estimation"),
        Param("USE_STR", 1, 0, 1, "star tracker in estimation"),
        Param("STALE_S", 3.0, 0.5, 60.0, "a sensor without a valid sample this long is excluded"),
        Param("HB_TIMEOUT_S", 3.0, 0.5, 60.0, "a node without heartbeat this long is silent"),
        Param("WHEEL_SAT_RPM", 3800.0, 100.0, 6000.0,
              "wheel speed that asks for momentum dumping (the motor tops out at 4300 rpm, docs/reference.md)"),
        Param("WHEEL_LIMIT_RPM", 4250.0, 100.0, 6000.0, "wheel speed that forces SAFE"),
        Param("WHEEL_FRIC_MNM", 1.0, 0.05, 10.0, "wheel friction estimate that is reported "
              "(flightsw/adcs/wheel_health.py; a healthy wheel is near 0, stall torque 4.97 mN m)"),
        Param("WHEEL_SEIZE_MNM", 3.0, 0.1, 10.0, "friction estimate of a seized wheel: SAFE until CLEAR_FAULTS"),
        Param("WHEEL_FRIC_TAU_S", 10.0, 1.0, 600.0, "time constant of the friction estimate's low-pass, s"),
        Param("FROZEN_SAMPLES", 10, 0, 1000, "valid samples in a row with identical raw fields that make a sensor "
              "frozen (0: no check)"),
        Param("WHEEL_TORQUE_MODE", 1, 0, 1, "1: command wheel torque (controller ramps the speed) instead of "
              "the ESL speed command"),
        Param("TARGET_LAT_DEG", 0.0, -90.0, 90.0, "ground target latitude"),
        Param("TARGET_LON_DEG", 0.0, -180.0, 180.0, "ground target longitude"),
    )
    CHANNELS = (
        Channel("MODE", type="i32"), Channel("SUBMODE", type="text"), Channel("Q_EST", type="f32[4]"),
        Channel("W_EST", "rad/s", type="f32[3]"),
        Channel("SIGMA_ATT_DEG", "deg"), Channel("SIGMA_RATE_DEG_S", "deg/s"), Channel("Q_TARGET", type="f32[4]"),
        Channel("W_TARGET", "rad/s", type="f32[3]"), Channel("ATT_ERROR_DEG", "deg"),
        Channel("WHEEL_RPM", "rpm", type="f32[3]"),
        Channel("WHEEL_CMD_RPM", "rpm", type="f32[3]"), Channel("MTQ_COUNTS", "10 ms", type="i32[3]"),
        Channel("DIPOLE_AM2", "A m^2", type="f32[3]"),
        Channel("ECLIPSE", type="bool"), Channel("RATE_BO_DEG_S", "deg/s"), Channel("SENSORS_USED", type="text"),
        Channel("GATED", type="i32"), Channel("EKF_NIS"), Channel("EKF_HEALTH", type="text"),
        Channel("EKF_INERTIA_ERR", type="f32[3]"),
        Channel("H_WHEELS_MNMS", "mNms"),
        Channel("WHEEL_FRICTION_MNM", "mN m", type="f32[3]"),
    ) + DERIVED_CHANNELS
    EVENTS = (
        EventType("MODE_CHANGE", "INFO", "mode {mode} ({reason})"),
        EventType("EST_INIT", "INFO", "estimator started from {source}"),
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
        EventType("COMMAND", "INFO", "command {name}: {result}"),
    ) + LINK_EVENTS
    COMMANDS = (
        CommandType("SET_MODE", (Arg("mode", 0, 1),), "cmd_set_mode", doc="0 SAFE, 1 NOMINAL"),
        CommandType("CLEAR_FAULTS", (), "cmd_clear_faults"),
        CommandType("SET_TARGET", (Arg("lat_deg", -90, 90), Arg("lon_deg", -180, 180)), "cmd_set_target"),
        CommandType("WHEEL_TEST", (Arg("axis", 0, 2), Arg("rpm", -3000, 3000)), "cmd_wheel_test",
                    modes=(SAFE,), doc="spin one wheel in SAFE"),
        CommandType("TORQUER_TEST", (Arg("axis", 0, 2), Arg("counts", -MAX_ON_COUNTS, MAX_ON_COUNTS)), "cmd_torquer_test",
                    modes=(SAFE,), doc="fire one coil for counts x 10 ms in the next period, instead of B-dot"),
    )

    def __init__(self, catalogue, config: AdcsConfig, drivers: dict, tick_s: float = TICK_S,
                 params: dict[str, float] | None = None) -> None:
        super().__init__(params)
        self.name = "OBC ADCS"
        self.tick_s = tick_s
        self.cfg = config
        self.d = drivers                      # wheel, mag, css, fss, str, mtq, hb
        self.orbit = OnboardOrbit(config.tle_line1, config.tle_line2, config.epoch_utc, tick_s=tick_s)
        self.field = OnboardField(self.orbit)
        self.sun = OnboardSun(self.orbit, margin_deg=self.params["ECLIPSE_MARGIN_DEG"])
        self.inertia = np.diag(config.inertia_kgm2)
        self.on_time = OnTimeParams(max_dipole_am2=config.max_dipole_am2)
        self.ekf = self._new_ekf()
        self.bdot = BdotController(BdotParams(gain_nms=self.params["BDOT_GAIN"]))
        self.modes = ModeManager(self.params["DETUMBLE_RATE_DEG_S"] * DEG, self.params["DETUMBLE_HOLD_S"],
                                 self.params["FINE_ENTRY_DEG"], self.params["FINE_EXIT_DEG"],
                                 windows=list(config.windows))
        self.fdir = Fdir(self.emit, self.params["WHEEL_SAT_RPM"], self.params["WHEEL_LIMIT_RPM"],
                         diverge_window_s=DIVERGE_WINDOW_S)
        self.friction = {a: WheelFrictionEstimator(tick_s, self.params["WHEEL_FRIC_TAU_S"]) for a in AXES}
        self.scheduler = Scheduler(tick_s)
        self.scheduler.add("adcs_1hz", 1.0, CYCLE_PHASE, CYCLE_DEADLINE - CYCLE_PHASE).tasks.append(self.cycle)
        self.scheduler.add("adcs_10hz", 1.0 / (CONTROL_TICKS * tick_s), CONTROL_PHASE).tasks.append(self.control_step)
        self._ekf_tick: int | None = None
        self._h_ekf = np.zeros(3)                 # the wheel momentum the EKF's state was propagated with
        self.wheel_h = WheelMomentumHistory(WHEEL_IW, self.params["WHEEL_TLM_LAG_S"])
        self.propagator = MomentumPropagator(self.inertia)
        self._known_torque = np.zeros(3)          # coils and gravity gradient, body axes, this cycle
        self._last_target: tuple[str, np.ndarray] | None = None
        self._ctrl: tuple[tuple, QuaternionFeedback] | None = None
        self._ctrl_out = None                     # (target, command) of the latest control step
        self._torquer_test: tuple[int, int, int] | None = None
        self._wheel_hold_rpm: list[float] | None = None      # SAFE holds the wheels where they are
        self._wheel_test_rpm: dict[str, float] = {}          # WHEEL_TEST's speeds, over the hold in SAFE
        self._wheel_torque_cmd = np.zeros(3)
        self._dipole_eff = np.zeros(3)
        self._dumping = False
        self._last_mode = self.modes.mode
        self.tick = 0
        self.cycles = 0
        self.last_cycle_tick: int | None = None     # release tick of the last finished cycle

    # ------------------------------------------------------------------ node protocol
    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        self.scheduler.run(tick)

    # ------------------------------------------------------------------ commands
    def cmd_set_mode(self, mode: float) -> str:
        self.modes.request(self.t_s, MODES[int(mode)], "ground command")
        return f"mode {self.modes.mode}"

    def cmd_clear_faults(self) -> str:
        self.fdir.clear(self.t_s)
        return "cleared"

    def cmd_set_target(self, lat: float, lon: float) -> str:
        self.set_param("TARGET_LAT_DEG", lat)
        self.set_param("TARGET_LON_DEG", lon)
        return f"target {lat:.4f} {lon:.4f}"

    def cmd_wheel_test(self, axis: float, rpm: float) -> str:
        if self.d["wheel"].telemetry[AXES[int(axis)]].tick < 0:
            raise CommandRefused("no wheel telemetry yet")
        self._wheel_test_rpm[AXES[int(axis)]] = float(rpm)
        return f"wheel {AXES[int(axis)]} to {rpm:g} rpm"

    def command(self, name: str, args: tuple[float, ...] = (), mode: str | None = None) -> str:
        try:
            result = super().command(name, args, self.modes.mode if mode is None else mode)
        except CommandRefused as exc:
            self.emit(self.t_s, "COMMAND", name=name, result=f"refused: {exc}")
            raise
        self.emit(self.t_s, "COMMAND", name=name, result=result)
        return result

    def cmd_torquer_test(self, axis: float, counts: float) -> str:
        c = [0, 0, 0]
        c[int(axis)] = int(counts)
        self._torquer_test = tuple(c)
        return f"coil {AXES[int(axis)]} {int(counts) * 10} ms next period"

    @property
    def t_s(self) -> float:
        return self.tick * self.tick_s

    @property
    def estimate_time_s(self) -> float | None:
        """Onboard time of the estimate in Q_EST / W_EST (its last fused sample), None before one."""
        return None if self._ekf_tick is None or not self.ekf.initialised else self._ekf_tick * self.tick_s

    # ------------------------------------------------------------------ the cycle
    def _measurements(self, tick: int) -> list[tuple[int, list[VectorMeasurement]]]:
        """The samples to fuse this cycle, grouped by sample tick (oldest first): every valid sample
        taken since the estimator's last one (FUSE_ALL_SAMPLES; else the latest of each sensor),
        sensors FDIR excluded left out; the CSS only when no FSS sample is used."""
        excluded, p = self.fdir.state.excluded, self.params
        since = self._ekf_tick if self._ekf_tick is not None else tick - PERIOD_TICKS
        pick = (lambda xs: xs) if p["FUSE_ALL_SAMPLES"] else (lambda xs: xs[-1:])
        out: dict[int, list[VectorMeasurement]] = {}

        def add(k: int, m: VectorMeasurement) -> None:
            out.setdefault(k, []).append(m)
        if p["USE_MAG"] and "MAG" not in excluded:
            for s in pick([s for s in self.d["mag"].samples_since(since) if s.clean]):
                b_ref = self.field.b_eci_nt(s.sample_tick * self.tick_s)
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
            for s in css.samples_since(since)[-1:]:        # coarse and biased by albedo: the latest only
                add(s.sample_tick, VectorMeasurement(s.sun_sbc, self._sun_eci(s.sample_tick), css.sigma_rad, "CSS"))
        st = self.d["str"]
        if p["USE_STR"] and "STR" not in excluded and not st.stale(tick):
            for s in pick(st.samples_since(since)):
                for i in range(3):
                    add(s.sample_tick, VectorMeasurement(s.body_sbc[i], s.ref_eci[i], p["STR_SIGMA_DEG"] * DEG, "STR"))
        return sorted(out.items())

    def _sun_eci(self, tick: int) -> np.ndarray:
        """The onboard Sun direction (J2000, unit) seen from the onboard orbit position at ``tick``."""
        t = tick * self.tick_s
        return self.sun.direction_eci(t, self.orbit.eci(t)[0])

    def _sensor_ok(self, tick: int) -> dict[str, bool]:
        stale = round(self.params["STALE_S"] / self.tick_s)
        ok = {}
        for key, name in SENSOR_DRIVERS:
            drv = self.d[key]
            # a sun sensor or the tracker may rightly have no solution (eclipse, exclusion): only a
            # silent device (no frame at all) is a fault for them; the magnetometer must be valid
            fresh = drv.last_frame_tick >= 0 and tick - drv.last_frame_tick <= stale
            ok[name] = fresh and (drv.last_tick >= 0 and tick - drv.last_tick <= stale if key == "mag" else True)
        return ok

    def _wheel_state(self) -> tuple[np.ndarray, dict[str, float]]:
        """Measured wheel speeds (rad/s, and rpm by axis); each new telemetry point goes to ``wheel_h``."""
        tlm = self.d["wheel"].telemetry
        rpm = {a: tlm[a].speed_rpm for a in AXES}
        w = np.array([rpm[a] * RPM for a in AXES])
        for i, a in enumerate(AXES):
            if tlm[a].tick >= 0:
                self.wheel_h.note(i, tlm[a].tick * self.tick_s, w[i])
        return w, rpm

    def _read_inputs(self, tick: int) -> "CycleInputs":
        """Stage 1: everything the cycle uses from the drivers, read at once."""
        p = self.params
        w_speed, rpm = self._wheel_state()
        hb = self.d["hb"]
        tlm_w = self.d["wheel"].telemetry
        return CycleInputs(
            tick=tick, t=tick * self.tick_s, orbit=self.orbit.state(tick), w_speed=w_speed, rpm=rpm,
            h_w=w_speed * WHEEL_IW, meas=self._measurements(tick),
            silent={n for n in hb.nodes if hb.silent(n, round(p["HB_TIMEOUT_S"] / self.tick_s))},
            friction={a: self.friction[a].update(tlm_w[a].tick, tlm_w[a].speed_rpm, tlm_w[a].duty_fraction)
                      for a in AXES if tlm_w[a].tick >= 0},
            frozen={name for key, name in SENSOR_DRIVERS
                    if p["FROZEN_SAMPLES"] and self.d[key].repeats >= p["FROZEN_SAMPLES"]},
            sensor_ok=self._sensor_ok(tick), open_coils=self.d["mtq"].open_coils,
            fss_valid=self.d["fss"].valid, mag=self.d["mag"].clean_sample,
            wheels_reporting=all(tlm_w[a].tick >= 0 for a in AXES))

    def _known_body_torque(self, q_bi: np.ndarray, r_eci: np.ndarray, mag) -> np.ndarray:
        """The external torque the flight knows (N m, body): the coils' m x B over this period, and
        the gravity gradient at the estimate (KNOWN_GG)."""
        torque = quat.cross3(self._dipole_eff, self._b_body_est(mag))
        if self.params["KNOWN_GG"]:
            torque = torque + gravity_gradient_torque(q_bi, r_eci, self.inertia)
        return torque

    def _ekf_propagate_to(self, tick: int) -> None:
        """The EKF from its time to ``tick``. The wheels' reaction is the change of their measured
        momentum between the two times, so that over any span it sums to the momentum they took
        (the value used at one end is the one the next interval starts from)."""
        dt = (tick - self._ekf_tick) * self.tick_s
        if dt <= 0:
            return
        h1 = self.wheel_h.at(tick * self.tick_s)
        self.ekf.propagate(dt, self.inertia, 0.5 * (self._h_ekf + h1), self._known_torque - (h1 - self._h_ekf) / dt,
                           self._field_sbc_t(0.5 * (self._ekf_tick + tick) * self.tick_s))
        self._ekf_tick, self._h_ekf = tick, h1

    def _field_sbc_t(self, t: float) -> np.ndarray | None:
        """The onboard field model at ``t`` in body axes of the estimate (T), for the EKF's dipole
        states (None when the EKF was built without them: nothing to compute; EKF_DIPOLE_NOISE
        takes effect when the EKF is next built)."""
        if not self.ekf.has_dipole_states:
            return None
        return quat.to_dcm(self.ekf.q_bi) @ self.field.b_eci_nt(t) * 1e-9

    def _estimate(self, x: "CycleInputs") -> Iterator[None]:
        """Stage 2: the EKF propagated to each sample group's time and updated there, one step each."""
        ekf = self.ekf
        flat = [m for _, ms in x.meas for m in ms]
        if not ekf.initialised:
            if len(flat) >= 2:
                try:
                    sol = q_method([m.b_sbc for m in flat], [m.r_ref for m in flat], [m.sigma_rad for m in flat])
                except ValueError:
                    return
                ekf.initialise(sol.q_bi, np.zeros(3))
                self._ekf_tick = x.meas[-1][0]
                self._h_ekf = self.wheel_h.at(self._ekf_tick * self.tick_s)
                self.emit(x.t, "EST_INIT", source="+".join(sorted({m.name for m in flat})))
            return
        self._known_torque = self._known_body_torque(ekf.q_bi, x.orbit.r_eci_m, x.mag)
        gated = 0
        for sample_tick, ms in x.meas:
            self._ekf_propagate_to(sample_tick)
            gated += sum(not r.accepted for r in ekf.update(ms))
            yield
        if not x.meas:
            self._ekf_propagate_to(x.tick)
        self.tlm["GATED"] = gated

    @staticmethod
    def _b_body_est(mag) -> np.ndarray:
        """The field in body axes from the latest coil-free magnetometer sample ``mag`` (T)."""
        return mag.b_sbc_nt * 1e-9 if mag is not None else np.zeros(3)

    def _apply_params(self) -> None:
        """Parameters take effect at the next cycle, whoever set them (scenario, ground link)."""
        p, m, f = self.params, self.modes, self.fdir
        m.detumble_rate_rad_s, m.detumble_hold_s = p["DETUMBLE_RATE_DEG_S"] * DEG, p["DETUMBLE_HOLD_S"]
        m.fine_entry_deg, m.fine_exit_deg = p["FINE_ENTRY_DEG"], p["FINE_EXIT_DEG"]
        f.wheel_saturation_rpm, f.wheel_limit_rpm = p["WHEEL_SAT_RPM"], p["WHEEL_LIMIT_RPM"]
        f.friction_limit_nm, f.seized_nm = p["WHEEL_FRIC_MNM"] * 1e-3, p["WHEEL_SEIZE_MNM"] * 1e-3
        for est in self.friction.values():
            est.filter_s = p["WHEEL_FRIC_TAU_S"]
        self.sun.margin_rad = p["ECLIPSE_MARGIN_DEG"] * DEG
        self.wheel_h.lag_s = p["WHEEL_TLM_LAG_S"]
        if self.bdot.params.gain_nms != p["BDOT_GAIN"]:
            self.bdot.params = replace(self.bdot.params, gain_nms=p["BDOT_GAIN"])

    def _new_ekf(self) -> Ekf:
        p = self.params
        return Ekf(EkfParams(rate_random_walk_rad_s_sqrt_s=p["EKF_RATE_NOISE"],
                             torque_random_walk_nm_sqrt_s=p["EKF_TORQUE_NOISE"],
                             dipole_random_walk_am2_sqrt_s=p["EKF_DIPOLE_NOISE"],
                             inertia_random_walk_sqrt_s=p["EKF_J_NOISE"]))

    def _fdir_and_mode(self, x: "CycleInputs") -> "ModeDecision":
        """Stage 3: FDIR, then the mode state machine on the new estimate."""
        p = self.params
        self.tlm["EKF_HEALTH"] = self.ekf.health_reason if self.ekf.initialised else "not_initialised"
        faults = self.fdir.check(x.t, x.sensor_ok, x.silent, x.rpm,
                                 self.ekf.healthy if self.ekf.initialised else True,
                                 x.open_coils, x.frozen, x.friction)
        if faults.reinitialise:
            self.ekf = self._new_ekf()
            self._ekf_tick = None
            self.propagator = MomentumPropagator(self.inertia)
        q_est = self.ekf.q_bi if self.ekf.initialised else None
        w_est = self.ekf.w_bi if self.ekf.initialised else None
        rate_bo = None
        if w_est is not None:
            a_bo = quat.to_dcm(q_est) @ x.orbit.a_oi.T
            rate_bo = float(np.linalg.norm(w_est - a_bo @ np.array([0.0, -x.orbit.orbit_rate_rad_s, 0.0])))
        converged = self.ekf.initialised and self.ekf.sigma_attitude_rad < p["CONVERGED_SIGMA_DEG"] * DEG
        sun_err = None
        if q_est is not None:
            sun_eci = self.sun.direction_eci(x.t, x.orbit.r_eci_m)
            sun_err = math.degrees(math.acos(max(-1.0, min(1.0, -(quat.to_dcm(q_est) @ sun_eci)[1]))))
        mode = self.modes.update(ModeInputs(x.t, rate_bo, converged, x.fss_valid, sun_err, faults.safe_reason))
        if mode != self._last_mode:
            self.emit(x.t, "MODE_CHANGE", mode=mode, reason=self.modes.history[-1][2])
            if mode == SAFE:
                self._wheel_hold_rpm = [x.rpm[a] for a in AXES]
                self.bdot.reset()
            self._last_mode = mode
        return ModeDecision(mode, q_est, w_est, rate_bo, faults.dump_requested)

    def _mass_model(self) -> np.ndarray:
        """The inertia the control flies (kg m^2): the configured model with the moment errors the
        EKF's inertia states have learnt, to 0.1 % (so it changes only when they move)."""
        if not (self.ekf.initialised and self.ekf.has_inertia_states):
            return self.inertia
        return self.inertia + np.diag(np.diag(self.inertia) * np.round(self.ekf.inertia_error, 3))

    def _controller(self, mode: str, period_s: float) -> QuaternionFeedback:
        """The quaternion feedback of the current parameters and mass model (kept while they do
        not change)."""
        p = self.params
        rate = p["CTRL_MAX_RATE_DEG_S"]
        if mode in (IMAGING, TARGET):
            rate = min(rate, p["APPR_RATE_DEG_S"])
        j = tuple(map(tuple, self._mass_model()))
        key = (p["CTRL_WN"], p["CTRL_ZETA"], rate, period_s, j)
        if self._ctrl is None or self._ctrl[0] != key:
            self._ctrl = (key, QuaternionFeedback(AttitudeControlParams(
                natural_frequency_rad_s=key[0], damping_ratio=key[1], max_slew_rate_rad_s=rate * DEG,
                period_s=period_s, inertia_sbc_kgm2=j)))
        return self._ctrl[1]

    def _attitude_control(self, tick: int, mode: str, q: np.ndarray, w: np.ndarray, w_speed: np.ndarray,
                          period_s: float) -> None:
        """Quaternion feedback on the mode's reference at ``tick``; the wheel commands are set."""
        t = tick * self.tick_s
        target = self.reference_at(t, mode)
        lead = self.params["CTRL_FF_LEAD_S"]
        window = self.modes.window(t)
        if window is not None:  # never past the window: the reference changes law there
            lead = max(0.0, min(lead, window.end_s - period_s - t))
        dw = np.zeros(3)
        if lead > 0.0:          # d(w_target)/dt at t + lead, central difference over one period
            w0 = self.reference_at(t + lead - 0.5 * period_s, mode).w_ti_t
            w1 = self.reference_at(t + lead + 0.5 * period_s, mode).w_ti_t
            dw = (np.asarray(w1) - np.asarray(w0)) / period_s
        elif self._last_target is not None and self._last_target[0] == mode:
            dw = (np.asarray(target.w_ti_t) - self._last_target[1]) / period_s
        self._last_target = (mode, np.asarray(target.w_ti_t))
        dist = quat.to_dcm(q) @ self.propagator.torque_i if self.params["CTRL_DIST_FF"] else None
        cmd = self._controller(mode, period_s).update(q, w, target.q_ti, target.w_ti_t,
                                                      wheel_speed_rad_s=w_speed, dw_ti_t=dw, disturbance_nm=dist)
        for i, a in enumerate(AXES):
            if self.params["WHEEL_TORQUE_MODE"]:
                self.d["wheel"].set(a, "torque", float(np.clip(cmd.wheel_torque_nm[i], -WHEEL_TORQUE_MAX_NM,
                                                               WHEEL_TORQUE_MAX_NM)))
            else:
                self.d["wheel"].set(a, "speed", float(cmd.wheel_speed_ref_rpm[i]))
        self._wheel_torque_cmd = np.asarray(cmd.wheel_torque_nm)
        self._ctrl_out = (target, cmd)

    def control_step(self, tick: int) -> None:
        """The 10 Hz attitude control (CTRL_FAST): the estimate propagated to now by momentum."""
        if not self.params["CTRL_FAST"] or self.modes.mode == SAFE or not self.propagator.seeded:
            return
        w_speed, _ = self._wheel_state()
        q, w = self.propagator.advance(tick * self.tick_s, self.wheel_h.at)
        self._attitude_control(tick, self.modes.mode, q, w, w_speed, CONTROL_TICKS * self.tick_s)

    def cycle(self, tick: int) -> Iterator[None]:
        """The 1 Hz cycle as steps: the scheduler runs one per tick from tick 190, the rest at tick
        199 (flightsw/scheduler.py). The first step takes every input from the drivers; the others
        work on that snapshot and the app's own state only, so the result is the same whichever
        ticks they run on (lockstep or real time)."""
        p = self.params
        self.cycles += 1
        self._apply_params()
        x = self._read_inputs(tick)
        yield
        if self.ekf.initialised:
            quiet = self.modes.mode in (IMAGING, TARGET)
            self.ekf.set_rate_noise(p["EKF_RATE_NOISE_POINTING" if quiet else "EKF_RATE_NOISE"])
        yield from self._estimate(x)
        if self.ekf.initialised:                 # the control stage flies from this estimate
            t_est = self._ekf_tick * self.tick_s
            b_field = self._field_sbc_t(t_est)
            j = self._mass_model()
            if not np.array_equal(j, self.propagator.j):
                self.propagator.set_inertia(j)
            self.propagator.seed(t_est, self.ekf.q_bi, self.ekf.w_bi, self._h_ekf, self._known_torque + (
                self.ekf.torque_bias_nm if b_field is None else self.ekf.unmodelled_torque_nm(b_field)))
        d = self._fdir_and_mode(x)
        yield
        # --- stage 4: control by mode ---
        dipole = np.zeros(3)
        safe = d.mode == SAFE
        if not safe:
            self._wheel_test_rpm.clear()          # a WHEEL_TEST ends with SAFE
        if safe or d.q_est is None:
            if safe:                               # B-dot is SAFE's, never a pointing mode's
                out = self.bdot.update(self._clean_b_tesla(tick, x.mag))
                dipole = out.dipole_sbc_am2 if out.valid else np.zeros(3)
            if (self._wheel_hold_rpm is None or not safe) and x.wheels_reporting:
                self._wheel_hold_rpm = [x.rpm[a] for a in AXES]      # where they are now
            for i, a in enumerate(AXES):
                if self._wheel_hold_rpm is not None:
                    self.d["wheel"].set(a, "speed", self._wheel_test_rpm.get(a, self._wheel_hold_rpm[i]))
            self._wheel_torque_cmd = np.zeros(3)
            self._ctrl_out = None
        else:
            if not p["CTRL_FAST"]:
                self._attitude_control(tick, d.mode, d.q_est, d.w_est, x.w_speed, PERIOD_TICKS * self.tick_s)
            dipole = self._dump(x.t, x.h_w, d.dump_requested, x.mag)
        yield
        # --- stage 5: actuation and telemetry ---
        try:
            on = dipole_to_on_times(dipole, self.on_time)
        except ValueError:
            on = dipole_to_on_times(np.zeros(3), self.on_time)
        if self._torquer_test is not None and d.mode == SAFE:
            counts, self._torquer_test = self._torquer_test, None
            on = replace(on, counts=counts, effective_dipole_am2=effective_dipole(counts, self.on_time))
        self.d["mtq"].command(on.counts)
        self._dipole_eff = np.asarray(on.effective_dipole_am2)
        self._publish(x, d, on)
        self.last_cycle_tick = tick

    def _clean_b_tesla(self, tick: int, mag) -> np.ndarray | None:
        if mag is None or "MAG" in self.fdir.state.excluded or mag.sample_tick <= tick - PERIOD_TICKS:
            return None
        return mag.b_sbc_nt * 1e-9

    def _dump(self, t: float, h_w: np.ndarray, requested: bool, mag) -> np.ndarray:
        """Cross-product dumping, only when the whole next torquer period is predicted in eclipse."""
        p = self.params
        h_mnms = float(np.linalg.norm(h_w)) * 1e3
        if h_mnms > p["DUMP_START_MNMS"] or requested:
            self._dumping = True
        elif h_mnms < p["DUMP_STOP_MNMS"]:
            self._dumping = False
        next_start = (math.floor(t) + 1.0)
        dark = self.sun.eclipse(next_start) and self.sun.eclipse(next_start + 1.0)
        b = self._b_body_est(mag)
        if not (self._dumping and dark) or not b.any():
            return np.zeros(3)
        return dump_dipole(h_w, b, MomentumDumpParams(gain_per_s=p["DUMP_GAIN"]))

    def reference_at(self, t: float, mode: str | None = None) -> ref.Reference | None:
        """The target attitude and rate of ``mode`` (default: the current mode) at onboard time ``t``
        s, from the onboard orbit and sun models: the continuous reference the controller samples
        and the mission metrics are measured against. None in SAFE (no attitude target)."""
        mode = self.modes.mode if mode is None else mode
        if mode == SAFE:
            return None
        r, v = self.orbit.eci(t)
        w = self.modes.window(t)
        if mode == IMAGING and w is not None:
            # the FMC pitch law runs over the whole window, approach included, so the pitch-rate
            # transient has settled when the strip (the last end - start - approach seconds) begins
            centre = 0.5 * (w.start_s + w.approach_s + w.end_s)
            return ref.fmc_imaging(r, v, t, centre, w.roll_deg * DEG,
                                   replace(ref.ReferenceParams(), fmc_factor=w.fmc_factor,
                                           fmc_window_s=2.0 * (centre - w.start_s)))
        if mode == TARGET and w is not None:
            return ref.target_tracking(r, v, t, w.lat_deg * DEG, w.lon_deg * DEG, w.alt_m, self.orbit.ecef_to_eci)
        return ref.sun_tracking(r, v, self.sun.direction_eci(t, r), t)

    def _publish(self, x: "CycleInputs", d: "ModeDecision", on) -> None:
        tlm = self.tlm
        target, cmd = self._ctrl_out if self._ctrl_out is not None else (None, None)
        tlm["MODE"] = MODE_IDS[d.mode]
        tlm["SUBMODE"] = self.modes.submode
        tlm["Q_EST"] = None if d.q_est is None else d.q_est.tolist()
        tlm["W_EST"] = None if d.w_est is None else d.w_est.tolist()
        if self.ekf.initialised:
            tlm["SIGMA_ATT_DEG"] = math.degrees(self.ekf.sigma_attitude_rad)
            tlm["SIGMA_RATE_DEG_S"] = math.degrees(self.ekf.sigma_rate_rad_s)
            tlm["EKF_NIS"] = self.ekf.nis_mean
            tlm["EKF_INERTIA_ERR"] = self.ekf.inertia_error.tolist()
        tlm["Q_TARGET"] = None if target is None else np.asarray(target.q_ti).tolist()
        tlm["W_TARGET"] = None if target is None else np.asarray(target.w_ti_t).tolist()
        if cmd is not None:
            tlm["WHEEL_CMD_RPM"] = [round(float(v), 1) for v in cmd.wheel_speed_ref_rpm]
            tlm["ATT_ERROR_DEG"] = math.degrees(cmd.error_angle_rad)
        tlm["WHEEL_RPM"] = [x.rpm[a] for a in AXES]
        tlm["MTQ_COUNTS"] = list(on.counts)
        tlm["DIPOLE_AM2"] = np.asarray(on.effective_dipole_am2).tolist()
        tlm["ECLIPSE"] = bool(self.sun.eclipse(x.t))
        tlm["RATE_BO_DEG_S"] = None if d.rate_bo is None else math.degrees(d.rate_bo)
        tlm["SENSORS_USED"] = "+".join(sorted({m.name for _, ms in x.meas for m in ms}))
        tlm["H_WHEELS_MNMS"] = float(np.linalg.norm(x.h_w)) * 1e3
        tlm["WHEEL_FRICTION_MNM"] = [round(self.friction[a].friction_nm * 1e3, 4) for a in AXES]


@dataclass
class CycleInputs:
    """What one estimator cycle reads from the drivers (stage 1), all at its release tick."""
    tick: int
    t: float
    orbit: object                       # flightsw/adcs/onboard/orbit.py OrbitState
    w_speed: np.ndarray                 # measured wheel speeds, rad/s
    rpm: dict[str, float]
    h_w: np.ndarray                     # wheel momentum, N m s, body axes
    meas: list[tuple[int, list[VectorMeasurement]]]
    silent: set[str]
    friction: dict[str, float]
    frozen: set[str]
    sensor_ok: dict[str, bool]
    open_coils: object
    fss_valid: bool
    mag: object                         # the latest coil-free magnetometer sample, or None
    wheels_reporting: bool


@dataclass
class ModeDecision:
    """Stage 3's output: the mode of this cycle and the estimate it was decided on."""
    mode: str
    q_est: np.ndarray | None
    w_est: np.ndarray | None
    rate_bo: float | None
    dump_requested: bool
