"""The link's telemetry messages, each built from the application's typed channels (``app.channel``).

    heartbeat     HEARTBEAT: MAV_TYPE_SPACECRAFT_ORBITER, autopilot GENERIC, base_mode
                  CUSTOM_MODE_ENABLED, custom_mode = ADCS mode id (the dialect's ADCS_MODE enum)
    current_mode  CURRENT_MODE: intended_custom_mode = the mode last commanded over the link, else the
                  current one (the protocol reads 0 as "unknown", which is also SAFE's id)
    attitude      ATTITUDE_QUATERNION of the EKF estimate (None until it is initialised)
    wheels, torquers, sensors, estimator, bus    ADCS_* of adcs.xml

Quaternion mapping. Ours is scalar last, Shuster: q_bi = [x, y, z, w], A(q_bi) maps inertial
(J2000) components to body components (flightsw/adcs/quaternion.py). MAVLink's is scalar first,
Hamilton, "body to NED": R(q) maps body components to the reference frame. For the same four
numbers Hamilton's R(q) equals Shuster's A(q) transposed, so q_bi read as a Hamilton quaternion is
exactly the body-to-inertial rotation: ATTITUDE_QUATERNION (q1, q2, q3, q4) = (w, x, y, z) of q_bi,
with the reference frame J2000 instead of NED (a spacecraft has no local NED frame).
rollspeed / pitchspeed / yawspeed = w_bi in body axes, rad/s.
"""
from __future__ import annotations

import math
from collections import Counter
from types import ModuleType

from bus.contract import TICK_S

SENSOR_BITS = {"MAG": 1, "CSS": 2, "FSS": 4, "STR": 8}
NAN = float("nan")
U32 = 0xFFFFFFFF


def sensor_bits(names: str) -> int:
    """The ADCS_SENSORS bit mask of a ``MAG+STR`` style list of sensor names."""
    return sum(bit for name, bit in SENSOR_BITS.items() if name in names.split("+"))


class Telemetry:
    """Builders of the link's telemetry; ``tick`` (SYNC tick, for time_boot_ms) is set by the link,
    ``host`` (the flight NodeHost, for the bus counters of ADCS_BUS) may be None."""

    def __init__(self, mod: ModuleType, app, stats: Counter, malformed: Counter, refused: Counter) -> None:
        self.mod, self.app = mod, app
        self.stats, self.malformed, self.refused = stats, malformed, refused
        self.host = None
        self.tick = 0
        self.mode_sent: int | None = None        # the mode of the last CURRENT_MODE
        self.intended_mode: int | None = None    # the mode last commanded over the link

    @property
    def time_boot_ms(self) -> int:
        return int(round(self.tick * TICK_S * 1000.0)) & U32

    def mode_changed(self) -> bool:
        return self.app.channel("ADCS_MODE") != self.mode_sent

    def heartbeat(self):
        mod = self.mod
        return mod.MAVLink_heartbeat_message(mod.MAV_TYPE_SPACECRAFT_ORBITER, mod.MAV_AUTOPILOT_GENERIC,
                                             mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                             self.app.channel("ADCS_MODE"), mod.MAV_STATE_ACTIVE, 3)

    def current_mode(self):
        mode = self.app.channel("ADCS_MODE")
        self.mode_sent = mode
        intended = mode if self.intended_mode is None else self.intended_mode
        return self.mod.MAVLink_current_mode_message(self.mod.MAV_STANDARD_MODE_NON_STANDARD, mode, intended)

    def attitude(self):
        ch = self.app.channel
        q, w = ch("Q_EST"), ch("W_EST")
        if any(math.isnan(x) for x in q + w):        # no estimate yet
            return None
        return self.mod.MAVLink_attitude_quaternion_message(
            self.time_boot_ms, q[3], q[0], q[1], q[2], w[0], w[1], w[2], (0.0, 0.0, 0.0, 0.0))

    def wheels(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_wheels_message(
            self.time_boot_ms, ch("WHEEL_SPEED_RPM"), ch("WHEEL_CMD_RPM"),
            [max(-32768, min(32767, d)) for d in ch("WHEEL_DUTY")], [m & 0xFF for m in ch("WHEEL_MODE")],
            [s & 0xFF for s in ch("WHEEL_STATUS")], ch("H_WHEELS_MNMS"))

    def torquers(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_torquers_message(self.time_boot_ms,
                                                      [max(-128, min(127, c)) for c in ch("MTQ_COUNTS")],
                                                      ch("DIPOLE_AM2"))

    def sensors(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_sensors_message(
            self.time_boot_ms, ch("MAG_CLEAN_NT"), ch("CSS_SUN"), ch("FSS_SUN"), ch("STR_STAR1_SBC"),
            sensor_bits(ch("SENSORS_VALID")), sensor_bits(ch("SENSORS_USED")))

    def estimator(self):
        ch = self.app.channel
        init = ch("EKF_INIT")
        q = ch("Q_EST") if init else [NAN] * 4
        w = ch("W_EST") if init else [NAN] * 3
        cov = ch("EKF_COV_DIAG")
        gated = max(0, min(255, ch("GATED"))) if init else 0
        return self.mod.MAVLink_adcs_estimator_message(
            self.time_boot_ms, q, w, cov, ch("SIGMA_ATT_DEG") if init else NAN, ch("EKF_NIS") if init else NAN,
            ch("ATT_ERROR_DEG"), ch("RATE_BO_DEG_S"), int(init), int(ch("EKF_HEALTHY")), gated, int(ch("FINE")))

    def bus(self):
        h = self.host
        return self.mod.MAVLink_adcs_bus_message(
            self.time_boot_ms, (h.frames_in if h else 0) & U32, (sum(h.rejects.values()) if h else 0) & U32,
            self.stats["rx_packets"] & U32, sum(self.malformed.values()) & U32, sum(self.refused.values()) & U32,
            self.stats["tx_packets"] & U32, self.stats["tx_dropped"] & U32)
