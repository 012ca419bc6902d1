"""The ADCS application's dictionary (F Prime's word): its parameters, telemetry channels, events
and commands, each with its bounds, type, severity or arguments; flightsw/component.py holds the
values behind them and the ground link (flightsw/tmtc/) exposes exactly these.

FDIR's events are declared with its detectors (flightsw/adcs/fdir.py ``FDIR_EVENTS``), the derived
channels with their sources (flightsw/adcs/telemetry.py ``DERIVED_CHANNELS``).
"""
from __future__ import annotations

from bus.contract import MAX_ON_COUNTS, WHEEL_SPEED_LIMIT_RPM
from flightsw.adcs.fdir import FDIR_EVENTS
from flightsw.adcs.modes import SAFE
from flightsw.adcs.telemetry import DERIVED_CHANNELS
from flightsw.component import Arg, Channel, CommandType, EventType, Param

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
    Param("WHEEL_SAT_RPM", 3800.0, 100.0, float(WHEEL_SPEED_LIMIT_RPM),
          "wheel speed that asks for momentum dumping (the motor tops out at 4300 rpm, docs/reference.md)"),
    Param("WHEEL_LIMIT_RPM", 4250.0, 100.0, float(WHEEL_SPEED_LIMIT_RPM), "wheel speed that forces SAFE"),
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
    EventType("COMMAND", "INFO", "command {name}: {result}"),
) + FDIR_EVENTS
COMMANDS = (
    CommandType("SET_MODE", (Arg("mode", 0, 1),), "cmd_set_mode", doc="0 SAFE, 1 NOMINAL"),
    CommandType("CLEAR_FAULTS", (), "cmd_clear_faults"),
    CommandType("SET_TARGET", (Arg("lat_deg", -90, 90), Arg("lon_deg", -180, 180)), "cmd_set_target"),
    CommandType("WHEEL_TEST", (Arg("axis", 0, 2), Arg("rpm", -3000, 3000)), "cmd_wheel_test",
                modes=(SAFE,), doc="spin one wheel in SAFE"),
    CommandType("TORQUER_TEST", (Arg("axis", 0, 2), Arg("counts", -MAX_ON_COUNTS, MAX_ON_COUNTS)), "cmd_torquer_test",
                modes=(SAFE,), doc="fire one coil for counts x 10 ms in the next period, instead of B-dot"),
)

