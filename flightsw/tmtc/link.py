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

Quaternion mapping. Ours is scalar last, Shuster: q_bi = [x, y, z, w], A(q_bi) maps inertial
(J2000) components to body components (flightsw/adcs/quaternion.py). MAVLink's is scalar first,
Hamilton, "body to NED": R(q) maps body components to the reference frame. For the same four
numbers Hamilton's R(q) equals Shuster's A(q) transposed, so q_bi read as a Hamilton quaternion is
exactly the body-to-inertial rotation: ATTITUDE_QUATERNION (q1, q2, q3, q4) = (w, x, y, z) of q_bi,
with the reference frame J2000 instead of NED (a spacecraft has no local NED frame): the attitude
of the body relative to J2000, R(q) maps body components to J2000 ones.
rollspeed / pitchspeed / yawspeed = w_bi in body axes, rad/s.

Security (MAVLink 2 signing, flightsw/tmtc/signing.py): telemetry and telemetry requests (the
parameter reads, COMMAND_LONG MAV_CMD_REQUEST_MESSAGE) may be unsigned; every other COMMAND_LONG and
PARAM_SET must be signed with the link's key and fresh: otherwise they are
refused (COMMAND_ACK DENIED / PARAM_VALUE with the unchanged value, and a STATUSTEXT) and counted
in ``refused`` by reason. Telemetry goes out signed. Malformed input is counted in ``malformed``
by reason and otherwise ignored. Telemetry goes to every ground station heard from (at most
MAX_PEERS); one whose packets were validly signed is never displaced by unsigned ones.

Endpoints: ``udpin:127.0.0.1:PORT`` listens (a port already bound is refused: no SO_REUSEADDR, so a
second sim cannot take the first one's traffic); ``udpout:127.0.0.1:PORT`` is the vehicle-initiated
link of PX4 and ArduPilot SITL: the link sends to a ground station listening there (QGroundControl,
``mavproxy.py --master udpin:127.0.0.1:14550``) from an ephemeral port and answers what comes back.
"""
from __future__ import annotations

import errno
import math
import socket
import time
from collections import Counter, deque

import flightsw.tmtc  # noqa: F401  (MAVLINK20 before pymavlink)
from bus.contract import TICK_S, TICKS_PER_S
from flightsw.adcs.modes import MODE_IDS          # the mode names and ids (the dialect's ADCS_MODE enum)
from flightsw.component import CommandRefused, Component, Param
from flightsw.tmtc import dialect, endpoint as ep
from flightsw.tmtc.commands import COMMAND_IDS, COMMAND_NAMES, MAV_CMD_SET_MESSAGE_INTERVAL, SEVERITY, param_id
from flightsw.tmtc.signing import make_parser, reset_parser, wall_timestamp

SYSTEM_ID = 1
COMPONENT_ID = 1                  # MAV_COMP_ID_AUTOPILOT1: the flight computer
MAX_DATAGRAMS_PER_TICK = 32       # bounded receive work per 5 ms tick
MAX_DATAGRAM = 2048
PARAMS_PER_TICK = 8               # PARAM_VALUE answers to a list request, paced
STATUSTEXT_PER_TICK = 8
STATUSTEXT_QUEUE = 64
STATUSTEXT_CHUNK = 50             # characters per STATUSTEXT (MAVLink 2 chunks longer texts by id)
MAX_PEERS = 8
PEER_TIMEOUT_S = 5.0              # wall clock: a ground station silent this long is forgotten
                                  # (ground stations send HEARTBEAT at 1 Hz)
PEER_STALE_S = 2.5                # silent this long (2.5 missed heartbeats): first to make room
MAX_RATE_HZ = 50.0
AUTH_REQUIRED = ("COMMAND_LONG", "PARAM_SET")
SENSOR_BITS = {"MAG": 1, "CSS": 2, "FSS": 4, "STR": 8}
NAN = float("nan")

# stream: (rate parameter, default Hz, message id attribute in the dialect, builder method)
STREAMS = (
    ("TM_HB_HZ", 1.0, "MAVLINK_MSG_ID_HEARTBEAT", "_heartbeat"),
    ("TM_ATT_HZ", 10.0, "MAVLINK_MSG_ID_ATTITUDE_QUATERNION", "_attitude"),
    ("TM_WHEELS_HZ", 5.0, "MAVLINK_MSG_ID_ADCS_WHEELS", "_wheels"),
    ("TM_MTQ_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_TORQUERS", "_torquers"),
    ("TM_SENSORS_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_SENSORS", "_sensors"),
    ("TM_EST_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_ESTIMATOR", "_estimator"),
    ("TM_BUS_HZ", 1.0, "MAVLINK_MSG_ID_ADCS_BUS", "_bus"),
    ("TM_MODE_HZ", 0.5, "MAVLINK_MSG_ID_CURRENT_MODE", "_current_mode"),   # the protocol's nominal rate
)
# COMMAND_LONG commands that only ask for telemetry: accepted unsigned (common.xml numbers)
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_SET_STANDARD_MODE = 262
UNSIGNED_COMMANDS = (MAV_CMD_REQUEST_MESSAGE,)


def _text(raw) -> str:
    """A char[] field as text (pymavlink gives str or bytes), NULs stripped, non-printables escaped."""
    t = raw.decode("ascii", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)
    t = t.rstrip("\x00")
    return t if t.isprintable() else repr(t)


def bind_socket(end: ep.Endpoint) -> socket.socket:
    """A non-blocking UDP socket for the link: bound to the endpoint (udpin; a port in use is a
    ValueError: SO_REUSEADDR is deliberately not set) or to an ephemeral loopback port (udpout)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    addr = end.address if end.kind == "udpin" else (ep.LOOPBACK, 0)
    try:
        sock.bind(addr)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise ValueError(f"MAVLink endpoint {end}: port {end.port} is already in use (another adcs sim or "
                             "ground station?); expected a free port") from None
        raise ValueError(f"MAVLink endpoint {end}: cannot bind ({exc.strerror})") from None
    sock.setblocking(False)
    return sock


class LinkParams(Component):
    """The link's own parameters: telemetry stream rates (simulation time), 0 = off."""
    PARAMS = tuple(Param(name, rate, 0.0, MAX_RATE_HZ, "stream rate, Hz (0 off)") for name, rate, _, _ in STREAMS)


class _Peers:
    """The ground stations heard from (their UDP source addresses); telemetry goes to each.

    At most MAX_PEERS. A peer that sent a validly signed packet is displaced only by another signed
    one: an unsigned newcomer replaces an unsigned peer (a stale one first, else the least recently
    heard) or, when every slot is signed, is not added (counted in ``peers_refused``); a signed
    newcomer replaces a stale peer first (a tool that has exited), else an unsigned one, else the
    least recently heard. ``fixed``: the udpout target, always sent to and never expired."""

    def __init__(self, sock: socket.socket, stats: Counter, fixed: tuple | None = None) -> None:
        self.sock, self.stats, self.fixed = sock, stats, fixed
        self.seen: dict[tuple, tuple[float, bool]] = {}      # addr -> (last heard, ever signed)

    def heard(self, addr: tuple, signed: bool = False) -> None:
        if addr == self.fixed:
            return
        old = self.seen.pop(addr, None)
        signed = signed or (old is not None and old[1])
        now = time.monotonic()
        if len(self.seen) >= MAX_PEERS:
            order = list(self.seen.items())                       # least recently heard first
            stale = [a for a, (t, sig) in order if now - t > PEER_STALE_S and (signed or not sig)]
            unsigned = [a for a, (_, sig) in order if not sig]
            victims = stale + unsigned + ([a for a, _ in order] if signed else [])
            if not victims:
                self.stats["peers_refused"] += 1
                return
            del self.seen[victims[0]]
        self.seen[addr] = (now, signed)

    def expire(self) -> None:
        now = time.monotonic()
        for addr in [a for a, (t, _) in self.seen.items() if now - t > PEER_TIMEOUT_S]:
            del self.seen[addr]

    @property
    def any(self) -> bool:
        return bool(self.seen) or self.fixed is not None

    def write(self, buf: bytes) -> None:
        for addr in ([self.fixed] if self.fixed is not None else []) + list(self.seen):
            try:
                self.sock.sendto(buf, addr)
                self.stats["tx_datagrams"] += 1
            except (BlockingIOError, InterruptedError):
                self.stats["tx_dropped"] += 1
            except OSError:
                self.stats["tx_dropped"] += 1
                self.seen.pop(addr, None)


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
        self.host = host                      # the flight NodeHost, for bus statistics (optional)
        self.endpoint = end
        self.mod = dialect.load()
        self.tick_s = TICK_S
        self.link_params = LinkParams()
        self.stats: Counter = Counter()       # rx/tx counts
        self.malformed: Counter = Counter()   # input dropped, by reason
        self.refused: Counter = Counter()     # commands / parameter sets refused for their signature
        self.sock = bind_socket(end)
        self.peers = _Peers(self.sock, self.stats, end.address if end.kind == "udpout" else None)
        self.mav = make_parser(self.mod, self.peers, system_id, component_id, key, sign_outgoing=True)
        self.system_id, self.component_id = system_id, component_id
        # parameter table: (MAVLink id, our name, owning component), applications first
        self.param_table: list[tuple[str, str, Component]] = []
        for comp in (app, self.link_params):
            for p in comp.PARAMS:
                self.param_table.append((param_id(p.name), p.name, comp))
        ids = [pid for pid, _, _ in self.param_table]
        if len(set(ids)) != len(ids):
            raise ValueError("MAVLink parameter ids are not unique (flightsw/tmtc/commands.py PARAM_SHORT_IDS)")
        self.param_index = {pid: i for i, pid in enumerate(ids)}
        missing = [c.name for c in app.COMMANDS if c.name not in COMMAND_IDS]
        if missing:
            raise ValueError(f"commands without a MAV_CMD id in flightsw/tmtc/commands.py: {missing}")
        self._cmd_types = {c.name: c for c in app.COMMANDS}
        mode_arg = self._cmd_types["SET_MODE"].args[0]
        self._selectable_modes = range(int(mode_arg.minimum), int(mode_arg.maximum) + 1)
        self._mode_sent: int | None = None     # the mode of the last CURRENT_MODE
        self._intended_mode: int | None = None
        self._stream_msg = {getattr(self.mod, attr): pname for pname, _, attr, _ in STREAMS}
        self._param_queue: deque[int] = deque()
        self._text_queue: deque[tuple[int, str]] = deque(maxlen=STATUSTEXT_QUEUE)
        self._text_id = 0
        app.add_event_listener(self._on_event)
        self.tick = 0
        self._handlers = {"PARAM_REQUEST_LIST": self._param_list, "PARAM_REQUEST_READ": self._param_read,
                          "PARAM_SET": self._param_set, "COMMAND_LONG": self._command_long}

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

    # ------------------------------------------------------------------ service
    def service(self, tick: int) -> None:
        """The link's work for SYNC ``tick``: input, answers, streams. Never blocks, never raises
        on input."""
        self.tick = tick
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
        for _ in range(min(PARAMS_PER_TICK, len(self._param_queue))):
            self._send_param(self._param_queue.popleft())
        for _ in range(min(STATUSTEXT_PER_TICK, len(self._text_queue))):
            self._send_text(*self._text_queue.popleft())
        if self.app.channel("ADCS_MODE") != self._mode_sent:
            self._send(self._current_mode())      # on every change, besides the stream
        for i, (pname, _rate, _attr, builder) in enumerate(STREAMS):
            rate = self.link_params.params[pname]
            if rate <= 0.0:
                continue
            period = max(1, round(1.0 / (rate * self.tick_s)))
            if (tick + i) % period == 0:
                msg = getattr(self, builder)()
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
        self.stats["rx_packets"] += 1
        self.peers.heard(addr, self.mav.auth == "ok")
        name = m.get_type()
        handler = self._handlers.get(name)
        if handler is None:
            return
        if name in AUTH_REQUIRED and self.mav.auth != "ok" and not (
                name == "COMMAND_LONG" and m.command in UNSIGNED_COMMANDS):
            self.refused[self.mav.auth] += 1
            self._refuse_unsigned(m, name, self.mav.auth)
            return
        try:
            handler(m)
        except Exception as exc:                # noqa: BLE001
            self.malformed["handler_error"] += 1
            self.statustext(3, f"link: {name} failed: {type(exc).__name__}")

    def _for_us(self, m) -> bool:
        return (m.target_system in (0, self.system_id)
                and getattr(m, "target_component", 0) in (0, self.component_id))

    # ------------------------------------------------------------------ parameters
    def _param_list(self, m) -> None:
        if self._for_us(m):
            self._param_queue = deque(range(len(self.param_table)))     # a new request restarts the list

    def _lookup(self, m) -> int | None:
        if getattr(m, "param_index", -1) >= 0 and m.get_type() == "PARAM_REQUEST_READ":
            return m.param_index if m.param_index < len(self.param_table) else None
        raw = m.param_id
        pid = (raw.decode("ascii", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)).rstrip("\x00")
        return self.param_index.get(pid)

    def _param_read(self, m) -> None:
        if not self._for_us(m):
            return
        i = self._lookup(m)
        if i is None:
            self.statustext(4, f"PARAM_REQUEST_READ refused: unknown parameter {_text(m.param_id)}")
            return
        self._send_param(i)

    def _param_set(self, m) -> None:
        if not self._for_us(m):
            return
        i = self._lookup(m)
        if i is None:
            self.statustext(4, f"PARAM_SET refused: unknown parameter {_text(m.param_id)}")
            return
        pid, name, comp = self.param_table[i]
        try:
            comp.set_param(name, float(m.param_value))
        except CommandRefused as exc:
            self.statustext(4, f"PARAM_SET {pid} refused: {exc}")
        self._send_param(i)

    def _send_param(self, i: int) -> None:
        pid, name, comp = self.param_table[i]
        self._send(self.mod.MAVLink_param_value_message(
            pid.encode("ascii"), float(comp.params[name]), self.mod.MAV_PARAM_TYPE_REAL32,
            len(self.param_table), i))

    # ------------------------------------------------------------------ commands
    def _ack(self, command: int, result: int, m) -> None:
        self._send(self.mod.MAVLink_command_ack_message(command, result, 0, 0, m.get_srcSystem(),
                                                        m.get_srcComponent()))

    def _refuse_unsigned(self, m, name: str, reason: str) -> None:
        text = f"{name} refused: {reason.replace('_', ' ')}"
        if name == "COMMAND_LONG":
            self._ack(m.command, self.mod.MAV_RESULT_DENIED, m)
        else:
            i = self._lookup(m)
            if i is not None:
                self._send_param(i)
        self.statustext(4, text)

    def _command_long(self, m) -> None:
        if not self._for_us(m):
            return
        mod = self.mod
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        if m.command == MAV_CMD_SET_MESSAGE_INTERVAL:
            self._ack(m.command, self._set_interval(params[0], params[1]), m)
            return
        if m.command == MAV_CMD_REQUEST_MESSAGE:
            self._request_message(params[0], params[1], m)
            return
        if m.command == MAV_CMD_DO_SET_STANDARD_MODE:
            self.statustext(4, f"DO_SET_STANDARD_MODE {params[0]:g}: no ADCS mode is a standard mode; "
                               "expected MAV_CMD_DO_SET_MODE with a custom mode")
            self._ack(m.command, mod.MAV_RESULT_FAILED, m)
            return
        name = COMMAND_NAMES.get(m.command)
        if m.command == MAV_CMD_DO_SET_MODE:
            if not math.isfinite(params[0]) or not int(params[0]) & mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                self.statustext(4, f"DO_SET_MODE base_mode {params[0]:g} refused: expected "
                                   "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and an ADCS_MODE in param2")
                self._ack(m.command, mod.MAV_RESULT_DENIED, m)
                return
            name, params = "SET_MODE", (params[1],)
        if name is None:
            self.statustext(4, f"COMMAND_LONG {m.command} unsupported")
            self._ack(m.command, mod.MAV_RESULT_UNSUPPORTED, m)
            return
        args = tuple(float(x) for x in params[:len(self._cmd_types[name].args)])
        try:
            self.app.command(name, args)            # the app emits the COMMAND event (STATUSTEXT)
        except CommandRefused:
            self._ack(m.command, mod.MAV_RESULT_DENIED, m)
            return
        except Exception as exc:                    # noqa: BLE001
            self.statustext(3, f"command {name} failed: {type(exc).__name__}: {exc}")
            self._ack(m.command, mod.MAV_RESULT_FAILED, m)
            return
        if name == "SET_MODE":
            self._intended_mode = int(args[0])
        self._ack(m.command, mod.MAV_RESULT_ACCEPTED, m)

    def _request_message(self, msg_id: float, index: float, m) -> None:
        """MAV_CMD_REQUEST_MESSAGE: COMMAND_ACK, then the message (AVAILABLE_MODES: all of them for
        param2 0, else the one of that 1-based index; a streamed message: its current value)."""
        mod = self.mod
        mid = int(msg_id) if math.isfinite(msg_id) else -1
        if mid == getattr(mod, "MAVLINK_MSG_ID_AVAILABLE_MODES", None):
            n = len(MODE_IDS)
            want = int(index) if math.isfinite(index) else -1
            if not 0 <= want <= n:
                self.statustext(4, f"REQUEST_MESSAGE AVAILABLE_MODES: no mode index {index:g}; expected 0 (all) "
                                   f"or 1..{n}")
                self._ack(m.command, mod.MAV_RESULT_DENIED, m)
                return
            self._ack(m.command, mod.MAV_RESULT_ACCEPTED, m)
            for i in ([want] if want else range(1, n + 1)):
                self._send(self._available_mode(i))
            return
        builder = next((b for _, _, attr, b in STREAMS if getattr(mod, attr) == mid), None)
        msg = getattr(self, builder)() if builder else None
        if msg is None:
            self.statustext(4, f"REQUEST_MESSAGE {msg_id:g}: " + ("not a message this link sends" if builder is None
                                                                  else "nothing to send yet"))
            self._ack(m.command, mod.MAV_RESULT_UNSUPPORTED if builder is None else mod.MAV_RESULT_TEMPORARILY_REJECTED, m)
            return
        self._ack(m.command, mod.MAV_RESULT_ACCEPTED, m)
        self._send(msg)

    def _available_mode(self, index: int):
        """AVAILABLE_MODES for the mode of 1-based ``index`` (ADCS_MODE id ``index - 1``)."""
        mod = self.mod
        names = {i: m for m, i in MODE_IDS.items()}
        custom = index - 1
        props = 0 if custom in self._selectable_modes else mod.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
        return mod.MAVLink_available_modes_message(len(MODE_IDS), index, mod.MAV_STANDARD_MODE_NON_STANDARD,
                                                   custom, props, names[custom].encode("ascii"))

    def _set_interval(self, msg_id: float, interval_us: float) -> int:
        pname = self._stream_msg.get(int(msg_id)) if math.isfinite(msg_id) else None
        if pname is None:
            self.statustext(4, f"SET_MESSAGE_INTERVAL: no stream for message {msg_id:g}")
            return self.mod.MAV_RESULT_DENIED
        if interval_us == 0:
            rate = next(r for n, r, _, _ in STREAMS if n == pname)
        elif interval_us < 0:
            rate = 0.0
        else:
            rate = 1e6 / interval_us
        try:
            self.link_params.set_param(pname, rate)
        except CommandRefused as exc:
            self.statustext(4, f"SET_MESSAGE_INTERVAL refused: {exc}")
            return self.mod.MAV_RESULT_DENIED
        return self.mod.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ events -> STATUSTEXT
    def _on_event(self, ev) -> None:
        self.statustext(SEVERITY.get(ev.severity, 6), f"{ev.name}: {ev.text}")

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (sent within the next ticks; the oldest is dropped when full)."""
        if len(self._text_queue) == self._text_queue.maxlen:
            self.stats["text_dropped"] += 1
        self._text_queue.append((severity, text))

    def _send_text(self, severity: int, text: str) -> None:
        data = text.encode("utf-8", "replace")
        chunks = [data[i:i + STATUSTEXT_CHUNK] for i in range(0, max(len(data), 1), STATUSTEXT_CHUNK)]
        if len(chunks) > 1 and len(chunks[-1]) == STATUSTEXT_CHUNK:
            chunks.append(b"")                      # an exact multiple needs a terminating chunk
        self._text_id = self._text_id % 65535 + 1
        text_id = self._text_id if len(chunks) > 1 else 0
        for seq, chunk in enumerate(chunks):
            self._send(self.mod.MAVLink_statustext_message(severity, chunk, text_id, seq))

    # ------------------------------------------------------------------ streams
    def _send(self, msg) -> None:
        s = self.mav.signing
        s.timestamp = max(s.timestamp, wall_timestamp())    # stamps follow the wall clock, as receivers expect
        self.mav.send(msg)
        self.stats["tx_packets"] += 1

    @property
    def time_boot_ms(self) -> int:
        return int(round(self.tick * self.tick_s * 1000.0)) & 0xFFFFFFFF

    def _heartbeat(self):
        mod = self.mod
        return mod.MAVLink_heartbeat_message(mod.MAV_TYPE_SPACECRAFT_ORBITER, mod.MAV_AUTOPILOT_GENERIC,
                                             mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                             self.app.channel("ADCS_MODE"), mod.MAV_STATE_ACTIVE, 3)

    def _current_mode(self):
        mode = self.app.channel("ADCS_MODE")
        self._mode_sent = mode
        intended = mode if self._intended_mode is None else self._intended_mode
        return self.mod.MAVLink_current_mode_message(self.mod.MAV_STANDARD_MODE_NON_STANDARD, mode, intended)

    def _attitude(self):
        ch = self.app.channel
        q, w = ch("Q_EST"), ch("W_EST")
        if any(math.isnan(x) for x in q + w):        # no estimate yet
            return None
        return self.mod.MAVLink_attitude_quaternion_message(
            self.time_boot_ms, q[3], q[0], q[1], q[2], w[0], w[1], w[2], (0.0, 0.0, 0.0, 0.0))

    def _wheels(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_wheels_message(
            self.time_boot_ms, ch("WHEEL_SPEED_RPM"), ch("WHEEL_CMD_RPM"),
            [max(-32768, min(32767, d)) for d in ch("WHEEL_DUTY")], [m & 0xFF for m in ch("WHEEL_MODE")],
            [s & 0xFF for s in ch("WHEEL_STATUS")], ch("H_WHEELS_MNMS"))

    def _torquers(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_torquers_message(self.time_boot_ms,
                                                      [max(-128, min(127, c)) for c in ch("MTQ_COUNTS")],
                                                      ch("DIPOLE_AM2"))

    @staticmethod
    def _sensor_bits(names: str) -> int:
        return sum(bit for name, bit in SENSOR_BITS.items() if name in names.split("+"))

    def _sensors(self):
        ch = self.app.channel
        return self.mod.MAVLink_adcs_sensors_message(
            self.time_boot_ms, ch("MAG_CLEAN_NT"), ch("CSS_SUN"), ch("FSS_SUN"), ch("STR_STAR1_SBC"),
            self._sensor_bits(ch("SENSORS_VALID")), self._sensor_bits(ch("SENSORS_USED")))

    def _estimator(self):
        ch = self.app.channel
        init = ch("EKF_INIT")
        q = ch("Q_EST") if init else [NAN] * 4
        w = ch("W_EST") if init else [NAN] * 3
        cov = ch("EKF_COV_DIAG")
        gated = max(0, min(255, ch("GATED"))) if init else 0
        return self.mod.MAVLink_adcs_estimator_message(
            self.time_boot_ms, q, w, cov, ch("SIGMA_ATT_DEG") if init else NAN, ch("EKF_NIS") if init else NAN,
            ch("ATT_ERROR_DEG"), ch("RATE_BO_DEG_S"), int(init), int(ch("EKF_HEALTHY")), gated, int(ch("FINE")))

    def _bus(self):
        h = self.host
        u32 = 0xFFFFFFFF
        return self.mod.MAVLink_adcs_bus_message(
            self.time_boot_ms, (h.frames_in if h else 0) & u32, (sum(h.rejects.values()) if h else 0) & u32,
            self.stats["rx_packets"] & u32, sum(self.malformed.values()) & u32, sum(self.refused.values()) & u32,
            self.stats["tx_packets"] & u32, self.stats["tx_dropped"] & u32)

    def report(self) -> dict:
        """Counters for a run's summary."""
        return {"endpoint": str(self.endpoint), **{k: int(v) for k, v in sorted(self.stats.items())},
                "malformed": dict(self.malformed), "refused": dict(self.refused)}
