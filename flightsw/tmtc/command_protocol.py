"""COMMAND_LONG on the link: the application commands and the standard ones, each answered by COMMAND_ACK.

    MAV_CMD_ADCS_* (35000-35004)     the application's commands (flightsw/tmtc/commands.py), run with
                                     ``app.command``: ACCEPTED, DENIED (refused; the app's COMMAND
                                     event says why), FAILED (it raised)
    MAV_CMD_SET_MESSAGE_INTERVAL     a stream's rate (flightsw/tmtc/streams.py)
    MAV_CMD_REQUEST_MESSAGE          a streamed message now, or AVAILABLE_MODES (param1 435; param2 0 =
                                     every mode, else the 1-based index, as QGroundControl asks): one
                                     per mode, standard_mode NON_STANDARD, custom_mode, mode_name; the
                                     modes SET_MODE cannot command are NOT_USER_SELECTABLE
    MAV_CMD_DO_SET_MODE              custom mode = SET_MODE (MAVProxy's `mode NOMINAL`)
    MAV_CMD_DO_SET_STANDARD_MODE     FAILED: no ADCS mode is a standard one
"""
from __future__ import annotations

import math
from types import ModuleType
from typing import Callable

from flightsw.adcs.modes import MODE_IDS          # the mode names and ids (the dialect's ADCS_MODE enum)
from flightsw.component import CommandRefused
from flightsw.tmtc.commands import COMMAND_IDS, COMMAND_NAMES, MAV_CMD_SET_MESSAGE_INTERVAL
from flightsw.tmtc.streams import Streams
from flightsw.tmtc.telemetry import Telemetry

MAV_CMD_REQUEST_MESSAGE = 512     # common.xml numbers
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_SET_STANDARD_MODE = 262
UNSIGNED_COMMANDS = (MAV_CMD_REQUEST_MESSAGE,)    # they only ask for telemetry: accepted unsigned


class CommandProtocol:
    """COMMAND_LONG -> the application, the streams or the telemetry, and the COMMAND_ACK."""

    def __init__(self, mod: ModuleType, app, streams: Streams, telemetry: Telemetry, send: Callable,
                 statustext: Callable[[int, str], None], for_us: Callable[[object], bool]) -> None:
        self.mod, self.app, self.streams, self.telemetry = mod, app, streams, telemetry
        self.send, self.statustext, self.for_us = send, statustext, for_us
        missing = [c.name for c in app.COMMANDS if c.name not in COMMAND_IDS]
        if missing:
            raise ValueError(f"commands without a MAV_CMD id in flightsw/tmtc/commands.py: {missing}")
        self._types = {c.name: c for c in app.COMMANDS}
        mode_arg = self._types["SET_MODE"].args[0]
        self._selectable_modes = range(int(mode_arg.minimum), int(mode_arg.maximum) + 1)

    def ack(self, command: int, result: int, m) -> None:
        self.send(self.mod.MAVLink_command_ack_message(command, result, 0, 0, m.get_srcSystem(),
                                                       m.get_srcComponent()))

    def deny(self, m) -> None:
        """A command refused before it was tried (its signature): COMMAND_ACK DENIED."""
        self.ack(m.command, self.mod.MAV_RESULT_DENIED, m)

    def _refuse(self, m, result: int, text: str) -> None:
        self.statustext(4, text)
        self.ack(m.command, result, m)

    def command_long(self, m) -> None:
        if not self.for_us(m):
            return
        mod = self.mod
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        if m.command == MAV_CMD_SET_MESSAGE_INTERVAL:
            refusal = self.streams.set_interval(params[0], params[1])
            if refusal:
                self.statustext(4, refusal)
            self.ack(m.command, mod.MAV_RESULT_DENIED if refusal else mod.MAV_RESULT_ACCEPTED, m)
            return
        if m.command == MAV_CMD_REQUEST_MESSAGE:
            self._request_message(params[0], params[1], m)
            return
        if m.command == MAV_CMD_DO_SET_STANDARD_MODE:
            self._refuse(m, mod.MAV_RESULT_FAILED, f"DO_SET_STANDARD_MODE {params[0]:g}: no ADCS mode is a "
                                                   "standard mode; expected MAV_CMD_DO_SET_MODE with a custom mode")
            return
        name = COMMAND_NAMES.get(m.command)
        if m.command == MAV_CMD_DO_SET_MODE:
            if not math.isfinite(params[0]) or not int(params[0]) & mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self._refuse(m, mod.MAV_RESULT_DENIED, f"DO_SET_MODE base_mode {params[0]:g} refused: expected "
                                                       "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and an ADCS_MODE in param2")
                return
            name, params = "SET_MODE", (params[1],)
        if name is None:
            self._refuse(m, mod.MAV_RESULT_UNSUPPORTED, f"COMMAND_LONG {m.command} unsupported")
            return
        args = tuple(float(x) for x in params[:len(self._types[name].args)])
        try:
            self.app.command(name, args)            # the app emits the COMMAND event (STATUSTEXT)
        except CommandRefused:
            self.ack(m.command, mod.MAV_RESULT_DENIED, m)
            return
        except Exception as exc:                    # noqa: BLE001
            self.statustext(3, f"command {name} failed: {type(exc).__name__}: {exc}")
            self.ack(m.command, mod.MAV_RESULT_FAILED, m)
            return
        if name == "SET_MODE":
            self.telemetry.intended_mode = int(args[0])
        self.ack(m.command, mod.MAV_RESULT_ACCEPTED, m)

    def _request_message(self, msg_id: float, index: float, m) -> None:
        """MAV_CMD_REQUEST_MESSAGE: COMMAND_ACK, then the message (AVAILABLE_MODES: all of them for
        param2 0, else the one of that 1-based index; a streamed message: its current value)."""
        mod = self.mod
        mid = int(msg_id) if math.isfinite(msg_id) else -1
        if mid == getattr(mod, "MAVLINK_MSG_ID_AVAILABLE_MODES", None):
            n = len(MODE_IDS)
            want = int(index) if math.isfinite(index) else -1
            if not 0 <= want <= n:
                self._refuse(m, mod.MAV_RESULT_DENIED, f"REQUEST_MESSAGE AVAILABLE_MODES: no mode index "
                                                       f"{index:g}; expected 0 (all) or 1..{n}")
                return
            self.ack(m.command, mod.MAV_RESULT_ACCEPTED, m)
            for i in ([want] if want else range(1, n + 1)):
                self.send(self._available_mode(i))
            return
        builder = self.streams.builder(mid)
        msg = getattr(self.telemetry, builder)() if builder else None
        if msg is None:
            self._refuse(m, mod.MAV_RESULT_UNSUPPORTED if builder is None else mod.MAV_RESULT_TEMPORARILY_REJECTED,
                         f"REQUEST_MESSAGE {msg_id:g}: " + ("not a message this link sends" if builder is None
                                                            else "nothing to send yet"))
            return
        self.ack(m.command, mod.MAV_RESULT_ACCEPTED, m)
        self.send(msg)

    def _available_mode(self, index: int):
        """AVAILABLE_MODES for the mode of 1-based ``index`` (ADCS_MODE id ``index - 1``)."""
        mod = self.mod
        names = {i: m for m, i in MODE_IDS.items()}
        custom = index - 1
        props = 0 if custom in self._selectable_modes else mod.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
        return mod.MAVLink_available_modes_message(len(MODE_IDS), index, mod.MAV_STANDARD_MODE_NON_STANDARD,
                                                   custom, props, names[custom].encode("ascii"))
