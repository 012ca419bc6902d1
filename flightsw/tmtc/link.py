"""The ground link of the flight software: MAVLink 2 over UDP, one system / one component.

A node of the flight host: ``on_sync(tick)`` calls ``service(tick)``, which (non-blocking, bounded
work per tick) reads the datagrams that arrived, answers them, and sends the telemetry streams due
at this tick. Streams therefore run on simulation time: in lockstep as fast as the run goes, in real
time on the wall clock.

What it offers (the declarations of the applications, flightsw/component.py, and nothing else:
every stream is built from typed channels read with ``app.channel(name)``, events arrive through
``app.add_event_listener``, parameters and commands through ``PARAMS`` / ``set_param`` and
``COMMANDS`` / ``command``; the flight host, when given, adds its bus counters to ADCS_BUS):

    HEARTBEAT            type MAV_TYPE_SPACECRAFT_ORBITER, autopilot GENERIC, base_mode
                         CUSTOM_MODE_ENABLED, custom_mode = ADCS mode id (the dialect's ADCS_MODE
                         enum = flightsw/adcs/modes.py: 0 SAFE 1 NOMINAL 2 IMAGING 3 TARGET)
    AVAILABLE_MODES      the standard modes protocol (development.xml): on MAV_CMD_REQUEST_MESSAGE
                         (param1 435, param2 0 = every mode, else the 1-based index, as
                         QGroundControl asks), one per mode: standard_mode NON_STANDARD, custom_mode,
                         mode_name; the modes SET_MODE cannot command are NOT_USER_SELECTABLE
    CURRENT_MODE         0.5 Hz (TM_MODE_HZ) and at once on every mode change; intended_custom_mode
                         = the mode last commanded over the link, else the current one (the protocol
                         reads 0 as "unknown", which is also SAFE's id)
    ATTITUDE_QUATERNION  the EKF estimate; sent once the estimator is initialised
    ADCS_* (adcs.xml)    wheels, torquers, raw sensor vectors, estimator state and covariance
                         diagonal, bus and link statistics
    PARAM_*              the parameter protocol over every application parameter and the link's
                         own stream rates (TM_*_HZ); all REAL32
    COMMAND_LONG/ACK     the application commands (ids in flightsw/tmtc/commands.py),
                         MAV_CMD_SET_MESSAGE_INTERVAL for the streams, MAV_CMD_REQUEST_MESSAGE (a
                         streamed message or AVAILABLE_MODES once), MAV_CMD_DO_SET_MODE (custom mode
                         = SET_MODE; MAVProxy's `mode NOMINAL`), MAV_CMD_DO_SET_STANDARD_MODE (FAILED:
                         no ADCS mode is a standard one)
    STATUSTEXT           every application event (severity mapped), and the link's refusals

The messages: flightsw/tmtc/telemetry.py (builders, the quaternion mapping), streams.py (rates),
param_protocol.py, command_protocol.py, statustext.py; the peers: peers.py.

Security (MAVLink 2 signing, flightsw/tmtc/signing.py): telemetry and telemetry requests (the
parameter reads, COMMAND_LONG MAV_CMD_REQUEST_MESSAGE) may be unsigned; every other COMMAND_LONG and
PARAM_SET must be signed with the link's key and fresh: otherwise they are
refused (COMMAND_ACK DENIED / PARAM_VALUE with the unchanged value, and a STATUSTEXT) and counted
in ``refused`` by reason. Telemetry goes out signed. Malformed input is counted in ``malformed``
by reason and otherwise ignored. Telemetry goes to every ground station heard from (at most
MAX_PEERS); one whose packets were validly signed is never displaced by unsigned ones. A packet
claiming the vehicle's own system id is the vehicle's telemetry sent back (validly signed and fresh,
so only its source tells it): it is dropped and counted as ``own_system_id``, and never makes a peer.

Endpoints: ``udpin:127.0.0.1:PORT`` listens (a port already bound is refused: no SO_REUSEADDR, so a
second sim cannot take the first one's traffic); ``udpout:127.0.0.1:PORT`` is the vehicle-initiated
link of PX4 and ArduPilot SITL: the link sends to a ground station listening there (QGroundControl,
``mavproxy.py --master udpin:127.0.0.1:14550``) from an ephemeral port and answers what comes back.
"""
from __future__ import annotations

from collections import Counter

import flightsw.tmtc  # noqa: F401  (MAVLINK20 before pymavlink)
from bus.contract import TICKS_PER_S
from flightsw.tmtc import dialect, endpoint as ep
from flightsw.tmtc.command_protocol import UNSIGNED_COMMANDS, CommandProtocol
from flightsw.tmtc.commands import SEVERITY
from flightsw.tmtc.param_protocol import ParamProtocol
from flightsw.tmtc.peers import Peers, bind_socket
from flightsw.tmtc.signing import make_parser, reset_parser, wall_timestamp
from flightsw.tmtc.statustext import StatusTexts
from flightsw.tmtc.streams import Streams
from flightsw.tmtc.telemetry import Telemetry

SYSTEM_ID = 1
COMPONENT_ID = 1                  # MAV_COMP_ID_AUTOPILOT1: the flight computer
MAX_DATAGRAMS_PER_TICK = 32       # bounded receive work per 5 ms tick
MAX_DATAGRAM = 2048
AUTH_REQUIRED = ("COMMAND_LONG", "PARAM_SET")


class MavlinkLink:
    """One MAVLink system on ``udpin:127.0.0.1:PORT`` (or sending to ``udpout:127.0.0.1:PORT``) in
    front of the ADCS application."""

    def __init__(self, app, endpoint: str, key: bytes, host=None, system_id: int = SYSTEM_ID,
                 component_id: int = COMPONENT_ID) -> None:
        if not isinstance(key, (bytes, bytearray)) or len(key) != 32:
            raise ValueError("MavlinkLink: the signing key must be 32 bytes (flightsw/tmtc/keys.py)")
        end = ep.parse(endpoint, "udpin")
        if end.kind == "udpout" and end.port == 0:
            raise ValueError(f"MAVLink endpoint {endpoint!r}: udpout needs the ground station's port, e.g. "
                             "udpout:127.0.0.1:14550")
        self.name = "MAVLINK"
        self.app = app
        self.endpoint = end
        self.mod = dialect.load()
        self.system_id, self.component_id = system_id, component_id
        self.stats: Counter = Counter()       # rx/tx counts
        self.malformed: Counter = Counter()   # input dropped, by reason
        self.refused: Counter = Counter()     # commands / parameter sets refused for their signature
        self.streams = Streams(self.mod)
        self.link_params = self.streams.params
        self.telemetry = Telemetry(self.mod, app, self.stats, self.malformed, self.refused)
        self.telemetry.host = host            # the flight NodeHost, for bus statistics (optional)
        self.texts = StatusTexts(self.mod, self._send, self.stats)
        self.params = ParamProtocol(self.mod, (app, self.link_params), self._send, self.statustext, self._for_us)
        self.param_table = self.params.table
        self.commands = CommandProtocol(self.mod, app, self.streams, self.telemetry, self._send, self.statustext,
                                        self._for_us)
        self.sock = bind_socket(end)
        self.peers = Peers(self.sock, self.stats, end.address if end.kind == "udpout" else None)
        self.mav = make_parser(self.mod, self.peers, system_id, component_id, key, sign_outgoing=True)
        app.add_event_listener(self._on_event)
        self._handlers = {"PARAM_REQUEST_LIST": self.params.request_list,
                          "PARAM_REQUEST_READ": self.params.request_read,
                          "PARAM_SET": self.params.set, "COMMAND_LONG": self.commands.command_long}

    # ------------------------------------------------------------------ node protocol
    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        self.service(tick)

    def close(self) -> None:
        self.sock.close()

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def host(self):
        """The flight NodeHost whose bus counters ADCS_BUS reports (None: zeros)."""
        return self.telemetry.host

    @host.setter
    def host(self, host) -> None:
        self.telemetry.host = host

    # ------------------------------------------------------------------ service
    def service(self, tick: int) -> None:
        """The link's work for SYNC ``tick``: input, answers, streams. Never blocks, never raises
        on input."""
        self.telemetry.tick = tick
        for _ in range(MAX_DATAGRAMS_PER_TICK):
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.stats["rx_errors"] += 1
                break
            self.stats["rx_datagrams"] += 1
            self.receive(data, addr)
        if tick % TICKS_PER_S == 0:
            self.peers.expire()
        if not self.peers.any:
            return                  # nobody listens: keep the latest events for the next ground station
        self.params.flush()
        self.texts.flush()
        if self.telemetry.mode_changed():
            self._send(self.telemetry.current_mode())      # on every change, besides the stream
        for builder in self.streams.due(tick):
            msg = getattr(self.telemetry, builder)()
            if msg is not None:
                self._send(msg)

    def receive(self, data: bytes, addr: tuple) -> None:
        """Parse one datagram on its own (a partial packet at its end is dropped and counted)."""
        try:
            m = self.mav.parse_char(data)
            while m is not None:
                self._dispatch(m, addr)
                m = self.mav.parse_char(b"")
        except Exception:                       # noqa: BLE001  (input must never stop the link)
            self.malformed["parser_error"] += 1
        if reset_parser(self.mav):
            self.malformed["truncated"] += 1

    def _dispatch(self, m, addr: tuple) -> None:
        mod = self.mod
        if isinstance(m, mod.MAVLink_bad_data):
            reason = str(getattr(m, "reason", ""))
            key = ("bad_prefix" if "prefix" in reason else "bad_crc" if "CRC" in reason
                   else "bad_length" if "length" in reason else "bad_flags" if "incompat" in reason
                   else "malformed")
            self.malformed[key] += 1
            return
        if isinstance(m, mod.MAVLink_unknown):
            self.malformed["unknown_id"] += 1
            return
        if m.get_srcSystem() == self.system_id:     # our own packet sent back: a reflection, not a ground
            self.malformed["own_system_id"] += 1
            return
        self.stats["rx_packets"] += 1
        self.peers.heard(addr, self.mav.auth == "ok")
        name = m.get_type()
        handler = self._handlers.get(name)
        if handler is None:
            return
        if name in AUTH_REQUIRED and self.mav.auth != "ok" and not (
                name == "COMMAND_LONG" and m.command in UNSIGNED_COMMANDS):
            self.refused[self.mav.auth] += 1
            (self.commands if name == "COMMAND_LONG" else self.params).deny(m)
            self.statustext(4, f"{name} refused: {self.mav.auth.replace('_', ' ')}")
            return
        try:
            handler(m)
        except Exception as exc:                # noqa: BLE001
            self.malformed["handler_error"] += 1
            self.statustext(3, f"link: {name} failed: {type(exc).__name__}")

    def _for_us(self, m) -> bool:
        return (m.target_system in (0, self.system_id)
                and getattr(m, "target_component", 0) in (0, self.component_id))

    # ------------------------------------------------------------------ out
    def _on_event(self, ev) -> None:
        self.statustext(SEVERITY.get(ev.severity, 6), f"{ev.name}: {ev.text}")

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (sent within the next ticks; the oldest is dropped when full)."""
        self.texts.add(severity, text)

    def _send(self, msg) -> None:
        s = self.mav.signing
        s.timestamp = max(s.timestamp, wall_timestamp())    # stamps follow the wall clock, as receivers expect
        self.mav.send(msg)
        self.stats["tx_packets"] += 1

    def report(self) -> dict:
        """Counters for a run's summary."""
        return {"endpoint": str(self.endpoint), **{k: int(v) for k, v in sorted(self.stats.items())},
                "malformed": dict(self.malformed), "refused": dict(self.refused)}
