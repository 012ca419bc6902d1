"""The ADCS application's telemetry: the 1 Hz cycle's stored channels (``publish``, the pipeline's
last stage) and the derived channels, computed only when read (flightsw/component.py ``source``).

The stored channels (``tlm[name]``) are declared in flightsw/adcs/dictionary.py; ``publish`` writes
them from the cycle's records once its commands are sent. The derived ones read the application's
own state at the moment the link asks, so a 10 Hz stream sees the live value:

    ADCS_MODE      i32     the mode id now (flightsw/adcs/modes.py MODE_IDS: 0 SAFE .. 3 TARGET)
    FINE           bool    NOMINAL's sub-mode is FINE (FSS), not COARSE
    WHEEL_SPEED_RPM, WHEEL_DUTY, WHEEL_MODE, WHEEL_STATUS   the last RW_TLM of each wheel (X, Y, Z):
                   f32[3] rpm, i32[3] PWM counts (1/1023), mode id, status flags
    MAG_CLEAN_NT   f32[3]  the latest coil-free magnetometer sample, body, nT
    CSS_SUN, FSS_SUN       f32[3]  the latest valid coarse / fine Sun vector, body, unit
    STR_STAR1_SBC  f32[3]  the latest star tracker sample's first star, body, unit
    SENSORS_VALID  text    the sensors whose newest frame is a valid sample and not stale, e.g. "CSS+MAG"
    EKF_INIT, EKF_HEALTHY  bool
    EKF_COV_DIAG   f32[6]  the diagonal of the EKF covariance: attitude error (rad^2), rate (rad/s)^2
    LINK_AUTH      i32[3]  secured frames refused as forged, refused out of step (a loss), refused
                           unchecked while backed off (flightsw/drivers/link_monitor.py, last check)
    LINK_LOST      text    secured streams without an authentic frame and wheels without a command
                           for 1 s, e.g. "RW_CMD_X+wheel_X"
"""
from __future__ import annotations

import math

import numpy as np

from bus.nodes import AXES
from flightsw.adcs.modes import COARSE, MODE_IDS
from flightsw.adcs.stages.inputs import SENSOR_DRIVERS
from flightsw.adcs.stages.records import ControlOutput, CycleInputs, ModeDecision
from flightsw.component import Channel

DERIVED_CHANNELS = (
    Channel("ADCS_MODE", "", "the mode id now", "i32", "_tlm_mode"),
    Channel("FINE", "", "NOMINAL sub-mode FINE", "bool", "_tlm_fine"),
    Channel("WHEEL_SPEED_RPM", "rpm", "wheel speeds, RW_TLM", "f32[3]", "_tlm_wheel_speed"),
    Channel("WHEEL_DUTY", "1/1023", "wheel PWM duty, RW_TLM", "i32[3]", "_tlm_wheel_duty"),
    Channel("WHEEL_MODE", "", "wheel controller modes, RW_TLM", "i32[3]", "_tlm_wheel_mode"),
    Channel("WHEEL_STATUS", "", "wheel controller status flags, RW_TLM", "i32[3]", "_tlm_wheel_status"),
    Channel("MAG_CLEAN_NT", "nT", "latest coil-free field sample, body", "f32[3]", "_tlm_mag"),
    Channel("CSS_SUN", "", "latest valid coarse Sun vector, body", "f32[3]", "_tlm_css"),
    Channel("FSS_SUN", "", "latest valid fine Sun vector, body", "f32[3]", "_tlm_fss"),
    Channel("STR_STAR1_SBC", "", "latest star tracker sample, first star, body", "f32[3]", "_tlm_str"),
    Channel("SENSORS_VALID", "", "sensors valid and fresh, '+'-joined", "text", "_tlm_sensors_valid"),
    Channel("EKF_INIT", "", "the estimator is initialised", "bool", "_tlm_ekf_init"),
    Channel("EKF_HEALTHY", "", "the estimator is initialised and healthy", "bool", "_tlm_ekf_healthy"),
    Channel("EKF_COV_DIAG", "rad^2, (rad/s)^2", "EKF covariance diagonal", "f32[6]", "_tlm_ekf_cov"),
    Channel("LINK_AUTH", "frames", "secured frames refused: forged, out of step, backed off", "i32[3]",
            "_tlm_link_auth"),
    Channel("LINK_LOST", "", "secured streams and wheel commands lost, '+'-joined", "text", "_tlm_link_lost"),
)


def publish(tlm: dict, x: CycleInputs, d: ModeDecision, on, flown: ControlOutput | None, ekf, submode: str,
            eclipse: bool, friction_nm: dict[str, float]) -> None:
    """The cycle's stored channels: inputs ``x``, decision ``d``, the on-times ``on`` sent, the
    control output the wheels fly (``flown``), the EKF, NOMINAL's sub-mode, the eclipse now and the
    wheels' friction estimates (N m)."""
    tlm["MODE"] = MODE_IDS[d.mode]
    tlm["SUBMODE"] = submode
    tlm["Q_EST"] = None if d.q_est is None else d.q_est.tolist()
    tlm["W_EST"] = None if d.w_est is None else d.w_est.tolist()
    if ekf.initialised:
        tlm["SIGMA_ATT_DEG"] = math.degrees(ekf.sigma_attitude_rad)
        tlm["SIGMA_RATE_DEG_S"] = math.degrees(ekf.sigma_rate_rad_s)
        tlm["EKF_NIS"] = ekf.nis_mean
        tlm["EKF_INERTIA_ERR"] = ekf.inertia_error.tolist()
    tlm["Q_TARGET"] = None if flown is None else np.asarray(flown.target.q_ti).tolist()
    tlm["W_TARGET"] = None if flown is None else np.asarray(flown.target.w_ti_t).tolist()
    if flown is not None:
        tlm["WHEEL_CMD_RPM"] = [round(float(v), 1) for v in flown.command.wheel_speed_ref_rpm]
        tlm["ATT_ERROR_DEG"] = math.degrees(flown.command.error_angle_rad)
    tlm["WHEEL_RPM"] = [x.rpm[a] for a in AXES]
    tlm["MTQ_COUNTS"] = list(on.counts)
    tlm["DIPOLE_AM2"] = np.asarray(on.effective_dipole_am2).tolist()
    tlm["ECLIPSE"] = bool(eclipse)
    tlm["RATE_BO_DEG_S"] = None if d.rate_bo is None else math.degrees(d.rate_bo)
    tlm["SENSORS_USED"] = "+".join(sorted({m.name for _, ms in x.meas for m in ms}))
    tlm["H_WHEELS_MNMS"] = float(np.linalg.norm(x.h_w)) * 1e3
    tlm["WHEEL_FRICTION_MNM"] = [round(friction_nm[a] * 1e3, 4) for a in AXES]


class AdcsTelemetry:
    """The sources of DERIVED_CHANNELS (a mixin of AdcsApp: ``modes``, ``ekf`` and the drivers ``d``)."""

    def _wheel_tlm(self, field: str) -> list:
        drv = self.d["wheel"]
        return [getattr(drv.telemetry[a], field) for a in drv.axes]

    def _tlm_mode(self) -> int:
        return MODE_IDS[self.modes.mode]

    def _tlm_fine(self) -> bool:
        return self.modes.submode != COARSE

    def _tlm_wheel_speed(self) -> list[float]:
        return self._wheel_tlm("speed_rpm")

    def _tlm_wheel_duty(self) -> list[int]:
        return self._wheel_tlm("duty")

    def _tlm_wheel_mode(self) -> list[int]:
        return self._wheel_tlm("mode")

    def _tlm_wheel_status(self) -> list[int]:
        return self._wheel_tlm("status")

    def _tlm_mag(self):
        s = self.d["mag"].clean_sample
        return None if s is None else s.b_sbc_nt.tolist()

    def _tlm_css(self):
        s = self.d["css"].sample
        return None if s is None or s.sun_sbc is None else s.sun_sbc.tolist()

    def _tlm_fss(self):
        s = self.d["fss"].sample
        return None if s is None else s.sun_sbc.tolist()

    def _tlm_str(self):
        s = self.d["str"].sample
        return None if s is None else s.body_sbc[0].tolist()

    def _tlm_sensors_valid(self) -> str:
        return "+".join(name for key, name in SENSOR_DRIVERS if self.d[key].valid)

    def _tlm_ekf_init(self) -> bool:
        return bool(self.ekf.initialised)

    def _tlm_ekf_healthy(self) -> bool:
        return self.ekf.healthy

    def _tlm_ekf_cov(self):
        return [float(self.ekf.P[i, i]) for i in range(6)] if self.ekf.initialised else None

    def _link_report(self):
        link = self.d.get("link")
        return None if link is None else link.last

    def _tlm_link_auth(self):
        r = self._link_report()
        return None if r is None else [r.forged, r.out_of_step, r.backoff]

    def _tlm_link_lost(self) -> str:
        r = self._link_report()
        return "" if r is None else "+".join(sorted(r.lost_streams) + [f"wheel_{a}" for a in sorted(r.wheels_without_command)])
