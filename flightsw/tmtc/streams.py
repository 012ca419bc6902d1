"""The link's telemetry streams: which message, at what rate (simulation time), due at which tick.

Each stream has a rate parameter of the link (``TM_*_HZ``, 0 = off, at most MAX_RATE_HZ), a default
rate, the message it sends and the name of its builder in flightsw/tmtc/telemetry.py. The ground
changes a rate with PARAM_SET or with the standard MAV_CMD_SET_MESSAGE_INTERVAL (common.xml: interval
in us, 0 = the default rate, -1 = off). Stream ``i`` of period ``p`` ticks is due when
``(tick + i) % p == 0``, so streams of one rate are spread over consecutive ticks.
"""
from __future__ import annotations

import math
from types import ModuleType

from bus.contract import TICK_S
from flightsw.component import CommandRefused, Component, Param

MAX_RATE_HZ = 50.0

# stream: (rate parameter, default Hz, message id attribute in the dialect, builder method)
STREAMS = (
    ("TM_HB_HZ", 1.0, "MAVLINK_MSG_ID_HEARTBEAT", "heartbeat"),
    ("TM_ATT_HZ", 10.0, "MAVLINK_MSG_ID_ATTITUDE_QUATERNION", "attitude"),
    ("TM_WHEELS_HZ", 5.0, "MAVLINK_MSG_ID_ADCS_WHEELS", "wheels"),
    ("TM_MTQ_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_TORQUERS", "torquers"),
    ("TM_SENSORS_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_SENSORS", "sensors"),
    ("TM_EST_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_ESTIMATOR", "estimator"),
    ("TM_BUS_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_BUS", "bus"),
    ("TM_MODE_HZ", 0.5, "MAVLINK_MSG_ID_CURRENT_MODE", "current_mode"),   # the protocol's nominal rate
)
DEFAULT_RATES = {name: rate for name, rate, _, _ in STREAMS}


class LinkParams(Component):
    """The link's own parameters: telemetry stream rates (simulation time), 0 = off."""
    PARAMS = tuple(Param(name, rate, 0.0, MAX_RATE_HZ, "stream rate, Hz (0 off)") for name, rate, _, _ in STREAMS)


class Streams:
    """The stream rates and their schedule on bus/contract.py's ticks (TICK_S)."""

    def __init__(self, mod: ModuleType) -> None:
        self.params = LinkParams()
        self._by_msg = {getattr(mod, attr): (pname, builder) for pname, _, attr, builder in STREAMS}

    def due(self, tick: int) -> list[str]:
        """The builders of the streams due at ``tick``, in STREAMS order."""
        out = []
        for i, (pname, _rate, _attr, builder) in enumerate(STREAMS):
            rate = self.params.params[pname]
            if rate <= 0.0:
                continue
            period = max(1, round(1.0 / (rate * TICK_S)))
            if (tick + i) % period == 0:
                out.append(builder)
        return out

    def builder(self, msg_id: int) -> str | None:
        """The builder of the stream of message ``msg_id`` (None: not a streamed message)."""
        return self._by_msg.get(msg_id, (None, None))[1]

    def set_interval(self, msg_id: float, interval_us: float) -> str | None:
        """MAV_CMD_SET_MESSAGE_INTERVAL; None when done, else the reason it was refused."""
        pname = self._by_msg.get(int(msg_id), (None,))[0] if math.isfinite(msg_id) else None
        if pname is None:
            return f"SET_MESSAGE_INTERVAL: no stream for message {msg_id:g}"
        if interval_us == 0:
            rate = DEFAULT_RATES[pname]
        elif interval_us < 0:
            rate = 0.0
        else:
            rate = 1e6 / interval_us
        try:
            self.params.set_param(pname, rate)
        except CommandRefused as exc:
            return f"SET_MESSAGE_INTERVAL refused: {exc}"
        return None
