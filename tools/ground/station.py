"""The ground station side of the MAVLink link, for the `adcs tlm / param / cmd` tools and tests.

A ``GroundLink`` talks to the flight link (``udpout:127.0.0.1:PORT`` to a listening flight side,
or ``udpin:127.0.0.1:PORT`` to wait for a vehicle-initiated one and answer it) as one ground system
(system 255, component 190, like a GCS), signs what it sends when given the key (timestamps from
the wall clock, so successive tools form one increasing stream), announces itself with a GCS
HEARTBEAT about once a second, and hands every received packet to its hooks (the tlog recorder is
one: pymavlink's ``setup_logfile`` writes nothing on UDP links, docs/reference.md).

On ``udpin`` the ground does not know the vehicle's address until the vehicle sends: a request waits
(within its --timeout) for the first packet of the vehicle's system id and goes to where it came
from. With a key, only the packets signed with it count as the vehicle's (``trusted``): its
address, the answers (PARAM_VALUE, COMMAND_ACK) and the reasons (STATUSTEXT) come from them alone;
an unsigned, badly signed, replayed or earlier-session packet is ignored and counted in
``ignored`` by reason, and a tool that got no trusted answer says what it ignored. Without a key
anything may answer in the vehicle's place: the tools warn.

Key discovery for the tools: ``--key FILE``, ``--passphrase TEXT`` or ``--passphrase-file FILE``
(flightsw/tmtc/keys.py), else ``$ADCS_MAVLINK_KEY`` (a key file), else the pointer file
``out/mavlink-link.json`` that ``adcs sim --mavlink`` writes in the current directory.

Exit status of every ground tool: 0 done, 1 refused (the flight side answered no: out of range,
unknown parameter or command, unsigned), 2 bad input (one line on stderr naming what and what was
expected), 3 nothing answered within --timeout.
"""
from __future__ import annotations

import json
import math
import os
import socket
import struct
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import flightsw.tmtc  # noqa: F401  (MAVLINK20 before pymavlink)
from flightsw.tmtc import dialect, endpoint as ep
from flightsw.tmtc.commands import COMMAND_IDS, COMMAND_NAMES, PARAM_ID_MAX, SEVERITY_NAMES
from flightsw.tmtc.keys import add_key_args, load_key, resolve_key
from flightsw.tmtc.signing import make_parser, reset_parser, wall_timestamp
from tools.ground.vehicle_socket import VehicleSocket

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190            # MAV_COMP_ID_MISSIONPLANNER
FLIGHT_SYSTEM_ID = 1
FLIGHT_COMPONENT_ID = 1
HEARTBEAT_PERIOD_S = 1.0
REASON_WAIT_S = 0.5               # how long to wait for the STATUSTEXT that explains an answer
POINTER_FILE = Path("out") / "mavlink-link.json"
KEY_ENV = "ADCS_MAVLINK_KEY"
EXIT_OK, EXIT_REFUSED, EXIT_TIMEOUT = 0, 1, 3
TLOG_STAMP = struct.Struct(">Q")  # tlog record: big-endian microseconds since 1970, then the packet


def seconds(option: str, value: float, allow_inf: bool = False) -> float:
    """``value`` if it is a number of seconds > 0 (finite unless ``allow_inf``); else ValueError."""
    if not (value > 0) or (math.isinf(value) and not allow_inf):
        kind = "a number of seconds > 0" + ("" if allow_inf else ", finite")
        raise ValueError(f"{option} {value:g}: expected {kind}")
    return value


def check_param_id(name: str) -> str:
    """A MAVLink parameter id: 1..16 printable ASCII characters; else ValueError."""
    if not name or len(name) > PARAM_ID_MAX or not (name.isascii() and name.isprintable()):
        raise ValueError(f"parameter {name!r}: expected a MAVLink parameter id of 1 to {PARAM_ID_MAX} printable "
                         "ASCII characters (`adcs param list` shows them)")
    return name


def command_id(name: str, args: tuple[float, ...] = ()) -> int:
    """The MAV_CMD id of a command name or number; ValueError naming what is expected."""
    if name.isdigit():
        if int(name) > 0xFFFF:
            raise ValueError(f"command {name}: expected a MAV_CMD id 0..65535 or a name "
                             f"({', '.join(sorted(COMMAND_IDS))})")
        cmd_id = int(name)
    elif name in COMMAND_IDS:
        cmd_id = COMMAND_IDS[name]
    else:
        raise ValueError(f"unknown command {name!r}; expected one of {', '.join(sorted(COMMAND_IDS))} or a "
                         "MAV_CMD id 0..65535")
    if len(args) > 7:
        raise ValueError(f"{name}: {len(args)} arguments; expected at most 7 (param1..param7)")
    return cmd_id


def find_key(path: str | None, passphrase: str | None = None, passphrase_file: str | None = None,
             link: str | None = None) -> bytes | None:
    """The signing key for a tool: --key / --passphrase / --passphrase-file, else $ADCS_MAVLINK_KEY,
    else the last sim's, when the tool talks to the last sim's link (no ``link`` given, or that one):
    another link's vehicle signs with another key, and a ground with a key ignores what is not
    signed with it."""
    key = resolve_key(path, passphrase, passphrase_file)
    if key is not None:
        return key
    if os.environ.get(KEY_ENV):
        return load_key(os.environ[KEY_ENV])
    if POINTER_FILE.exists() and (link is None or link == default_link()):
        try:
            key = json.loads(POINTER_FILE.read_text()).get("key")
        except (ValueError, OSError):
            key = None
        if key and Path(key).exists():
            return load_key(key)
    return None


def default_link() -> str:
    if POINTER_FILE.exists():
        try:
            flight = ep.parse(json.loads(POINTER_FILE.read_text())["endpoint"], "udpin")
            return str(ep.Endpoint("udpout" if flight.kind == "udpin" else "udpin", flight.host, flight.port))
        except (ValueError, OSError, KeyError, TypeError, AttributeError):
            pass
    return f"udpout:{ep.LOOPBACK}:{ep.DEFAULT_PORT}"


@dataclass
class Reply:
    ok: bool
    text: str
    data: dict = field(default_factory=dict)


class GroundLink:
    """One ground system on the flight link (module docstring); its socket is a VehicleSocket
    (tools/ground/vehicle_socket.py)."""

    def __init__(self, link: str, key: bytes | None = None) -> None:
        end = ep.parse(link, "udpout")
        if end.kind == "udpin" and end.port == 0:
            raise ValueError(f"--link {link!r}: udpin needs the port the flight side sends to, e.g. udpin:127.0.0.1:14550")
        self.endpoint = end
        self.mod = dialect.load()
        self._udp = VehicleSocket(end)
        self.mav = make_parser(self.mod, self._udp, GCS_SYSTEM_ID, GCS_COMPONENT_ID, key,
                               sign_outgoing=key is not None)
        self.keyed = key is not None
        self.ignored: Counter = Counter()      # packets not trusted as the vehicle's, by reason
        self.hooks: list[Callable[[object, float], None]] = []
        self.texts: list[tuple[float, str, str]] = []          # (wall time, severity, text)
        self._chunks: dict[int, list[bytes]] = {}
        self._last_hb = 0.0
        self.received = 0
        self.bad = 0

    def close(self) -> None:
        self._udp.close()

    def send(self, msg) -> None:
        s = self.mav.signing
        if s.sign_outgoing:
            s.timestamp = max(s.timestamp, wall_timestamp())
        self.mav.send(msg)

    def heartbeat(self) -> None:
        mod = self.mod
        self.send(mod.MAVLink_heartbeat_message(mod.MAV_TYPE_GCS, mod.MAV_AUTOPILOT_INVALID, 0, 0,
                                                mod.MAV_STATE_ACTIVE, 3))
        self._last_hb = time.monotonic()

    # ------------------------------------------------------------------ receive
    def poll(self, timeout: float) -> Iterator:
        """Messages received within ``timeout`` wall seconds (heartbeats sent meanwhile)."""
        deadline = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            if now - self._last_hb >= HEARTBEAT_PERIOD_S:
                self.heartbeat()
            left = deadline - now
            if left <= 0:
                return
            try:
                data = self._udp.recv(min(left, HEARTBEAT_PERIOD_S))
            except socket.timeout:
                continue
            except ConnectionRefusedError:          # nobody listening yet: ICMP port unreachable
                time.sleep(min(left, 0.05))
                continue
            yield from self._parse(*data)

    def _parse(self, data: bytes, addr: tuple) -> list:
        """The messages of one datagram; bad or unknown ones are counted and left out. Each message
        carries ``trusted``: from the vehicle's system id and, with a key, validly signed."""
        wall = time.time()
        out = []
        m = self.mav.parse_char(data)
        while m is not None:
            if isinstance(m, (self.mod.MAVLink_bad_data, self.mod.MAVLink_unknown)):
                self.bad += 1
            else:
                self.received += 1
                m.trusted = m.get_srcSystem() == FLIGHT_SYSTEM_ID and (not self.keyed or self.mav.auth == "ok")
                if m.trusted:
                    if self._udp.learn(addr):          # udpin: the vehicle's address, first heard
                        self.heartbeat()
                    self._note(m, wall)
                elif self.keyed:
                    self.ignored[self.mav.auth if m.get_srcSystem() == FLIGHT_SYSTEM_ID else "not_the_vehicle"] += 1
                for hook in self.hooks:
                    hook(m, wall)
                out.append(m)
            m = self.mav.parse_char(b"")
        reset_parser(self.mav)
        return out

    @property
    def vehicle_known(self) -> bool:
        return self._udp.known

    def answers(self, timeout: float) -> Iterator:
        """The trusted messages received within ``timeout`` s (udpin: the clock runs while the
        vehicle's address is still unknown, and nothing is sent to it before)."""
        for m in self.poll(timeout):
            if m.trusted:
                yield m

    def await_vehicle(self, timeout: float) -> float:
        """Wait (at most ``timeout`` s) until the vehicle's address is known; the time left."""
        deadline = time.monotonic() + timeout
        if not self.vehicle_known:
            for _ in self.answers(timeout):
                break
        return max(deadline - time.monotonic(), 0.0)

    def drain(self) -> list:
        """Every message already waiting, without blocking (for callers that drive time themselves)."""
        return [m for data in self._udp.waiting() for m in self._parse(*data)]

    def _note(self, m, wall: float) -> None:
        if m.get_type() != "STATUSTEXT":
            return
        raw = m.text if isinstance(m.text, bytes) else str(m.text).encode()
        sev = SEVERITY_NAMES.get(m.severity, str(m.severity))
        if not m.id:
            self.texts.append((wall, sev, raw.decode("utf-8", "replace")))
            return
        parts = self._chunks.setdefault(m.id, [])
        parts.append(raw)
        if len(raw) < 50:
            self.texts.append((wall, sev, b"".join(self._chunks.pop(m.id)).decode("utf-8", "replace")))

    def wait(self, predicate: Callable[[object], bool], timeout: float):
        """The first trusted message satisfying ``predicate`` within ``timeout`` s, else None."""
        for m in self.answers(timeout):
            if predicate(m):
                return m
        return None

    def _reason(self, since: float, *needles: str) -> str | None:
        deadline = time.monotonic() + REASON_WAIT_S
        while True:
            for t, _sev, text in self.texts:
                if t >= since and any(n in text for n in needles):
                    return text
            if time.monotonic() >= deadline:
                return None
            for _ in self.poll(0.05):
                pass

    # ------------------------------------------------------------------ parameters
    def param_list(self, timeout: float) -> dict[str, float] | None:
        mod = self.mod
        deadline = time.monotonic() + timeout
        self.await_vehicle(timeout)                 # the loop below keeps to the whole deadline
        self.heartbeat()
        self.send(mod.MAVLink_param_request_list_message(FLIGHT_SYSTEM_ID, FLIGHT_COMPONENT_ID))
        values: dict[int, tuple[str, float]] = {}
        count = None
        retried = False
        while time.monotonic() < deadline and (count is None or len(values) < count):
            for m in self.answers(min(0.5, max(deadline - time.monotonic(), 0.0))):
                if m.get_type() == "PARAM_VALUE":
                    count = m.param_count
                    values[m.param_index] = (_pid(m.param_id), m.param_value)
                    if len(values) >= count:
                        break
            if count is not None and len(values) < count and not retried:
                for i in set(range(count)) - set(values):
                    self.send(mod.MAVLink_param_request_read_message(FLIGHT_SYSTEM_ID, FLIGHT_COMPONENT_ID,
                                                                     b"", i))
                retried = True
        if count is None or len(values) < count:
            return None
        return {name: value for _, (name, value) in sorted(values.items())}

    def _param_answer(self, name: str, refusal: str, since: float, timeout: float):
        """The PARAM_VALUE of ``name``, or the flight side's STATUSTEXT ``refusal`` (a str), or None."""
        def answer(m) -> bool:
            if m.get_type() == "PARAM_VALUE":
                return _pid(m.param_id) == name
            return m.get_type() == "STATUSTEXT" and any(t >= since and t_ == refusal for t, _s, t_ in self.texts)
        m = self.wait(answer, timeout)
        if m is None or m.get_type() == "PARAM_VALUE":
            return m
        return refusal

    def param_get(self, name: str, timeout: float) -> Reply | None:
        """PARAM_REQUEST_READ; a Reply (not ok: the flight side knows no such parameter) or None."""
        check_param_id(name)
        timeout = self.await_vehicle(timeout)
        since = time.time()
        self.heartbeat()
        self.send(self.mod.MAVLink_param_request_read_message(FLIGHT_SYSTEM_ID, FLIGHT_COMPONENT_ID,
                                                              name.encode("ascii"), -1))
        m = self._param_answer(name, f"PARAM_REQUEST_READ refused: unknown parameter {name}", since, timeout)
        if isinstance(m, str):
            return Reply(False, m, {"name": name})
        if m is None:
            return None
        return Reply(True, f"{name} = {m.param_value:.7g}", {"name": name, "value": m.param_value})

    def param_set(self, name: str, value: float, timeout: float) -> Reply | None:
        check_param_id(name)
        if not math.isfinite(value):
            raise ValueError(f"parameter {name} value {value:g}: expected a finite number")
        timeout = self.await_vehicle(timeout)
        since = time.time()
        self.heartbeat()
        self.send(self.mod.MAVLink_param_set_message(FLIGHT_SYSTEM_ID, FLIGHT_COMPONENT_ID, name.encode("ascii"),
                                                     float(value), self.mod.MAV_PARAM_TYPE_REAL32))
        m = self._param_answer(name, f"PARAM_SET refused: unknown parameter {name}", since, timeout)
        if isinstance(m, str):
            return Reply(False, m, {"name": name})
        if m is None:
            return None
        ok = struct.pack("<f", m.param_value) == struct.pack("<f", float(value))
        text = f"{name} = {m.param_value:g}"
        if not ok:
            text = self._reason(since, f"PARAM_SET {name}", "PARAM_SET refused") or f"{name} refused, still {m.param_value:g}"
        return Reply(ok, text, {"name": name, "value": m.param_value})

    # ------------------------------------------------------------------ commands
    def command(self, name: str, args: tuple[float, ...], timeout: float) -> Reply | None:
        """COMMAND_LONG by our command name (or a MAV_CMD number as text); None on timeout."""
        mod = self.mod
        cmd_id = command_id(name, args)
        p = list(args) + [0.0] * (7 - len(args))
        timeout = self.await_vehicle(timeout)
        since = time.time()
        self.heartbeat()
        self.send(mod.MAVLink_command_long_message(FLIGHT_SYSTEM_ID, FLIGHT_COMPONENT_ID, cmd_id, 0, *p))
        ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd_id, timeout)
        if ack is None:
            return None
        result = mod.enums["MAV_RESULT"][ack.result].name if ack.result in mod.enums["MAV_RESULT"] else str(ack.result)
        ok = ack.result == mod.MAV_RESULT_ACCEPTED
        text = self._reason(since, f"command {COMMAND_NAMES.get(cmd_id, name)}:", "COMMAND_LONG refused",
                            f"COMMAND_LONG {cmd_id}", "SET_MESSAGE_INTERVAL") or result
        return Reply(ok, text, {"command": name, "id": cmd_id, "result": result})


def _pid(raw) -> str:
    return (raw.decode("ascii", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)).rstrip("\x00")


# ---------------------------------------------------------------------- tlog
class TlogWriter:
    """A MAVLink .tlog (what MAVProxy and mavlogdump read): per packet a big-endian uint64 of
    microseconds since 1970 (receive time) and the packet as received."""

    def __init__(self, path: Path) -> None:
        try:
            self.f = open(path, "wb")
        except OSError as exc:
            raise ValueError(f"tlog {path}: cannot be written ({exc.strerror}); expected a writable file path") from None
        self.count = 0

    def __call__(self, msg, wall: float) -> None:
        self.f.write(TLOG_STAMP.pack(int(wall * 1e6)) + bytes(msg.get_msgbuf()))
        self.count += 1

    def close(self) -> None:
        self.f.close()


def read_tlog(path: Path) -> Iterator[tuple[float, object]]:
    """(receive time s, message) of each packet of a tlog, decoded with the ADCS dialect."""
    mod = dialect.load()
    mav = make_parser(mod, None, 0, 0, None, False)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such tlog") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read as a tlog ({exc.strerror}); expected a .tlog file") from None
    i = 0
    while i + TLOG_STAMP.size < len(data):
        (usec,) = TLOG_STAMP.unpack_from(data, i)
        i += TLOG_STAMP.size
        if data[i] == 0xFD and i + 3 <= len(data):
            n = 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        elif data[i] == 0xFE and i + 2 <= len(data):
            n = 8 + data[i + 1]
        else:
            raise ValueError(f"{path}: not a MAVLink tlog (no MAVLink packet start at byte {i}; expected "
                             "8-byte time stamps each followed by a packet)")
        m = mav.parse_char(data[i:i + n])
        i += n
        reset_parser(mav)
        if m is not None and not isinstance(m, (mod.MAVLink_bad_data, mod.MAVLink_unknown)):
            yield usec / 1e6, m


# ---------------------------------------------------------------------- CLI helpers
def add_link_args(p, json_flag: bool = True) -> None:
    """The flags every ground tool shares."""
    p.add_argument("--link", default=None,
                   help="flight link endpoint: udpout:127.0.0.1:PORT to a listening flight side, udpin:127.0.0.1:PORT "
                        "to wait for one that sends (default: the last `adcs sim --mavlink`, else "
                        f"udpout:{ep.LOOPBACK}:{ep.DEFAULT_PORT})")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for an answer (default 5)")
    add_key_args(p, f"signing key file (32 raw bytes or 64 hex digits, mode 0600; default ${KEY_ENV}, else the "
                    "last sim's)")
    if json_flag:
        p.add_argument("--json", action="store_true", help="machine-readable output")


def args_key(args) -> bytes | None:
    return find_key(getattr(args, "key", None), getattr(args, "passphrase", None),
                    getattr(args, "passphrase_file", None), getattr(args, "link", None))


def open_link(args, need_key: bool = False) -> GroundLink:
    seconds("--timeout", args.timeout)
    key = args_key(args)
    if need_key and key is None:
        print("adcs: warning: no signing key (--key, --passphrase): the flight software refuses unsigned commands",
              file=__import__("sys").stderr)
    return GroundLink(args.link or default_link(), key)


def ignored_text(ignored: Counter) -> str:
    """What a keyed tool ignored (``; ignored 3 unsigned, 1 bad signature (...)``), or ``""``."""
    if not ignored:
        return ""
    parts = ", ".join(f"{n} {reason.replace('_', ' ')}" for reason, n in sorted(ignored.items()))
    return f"; ignored {parts} (not signed with this key: is it the vehicle's?)"


def print_reply(args, reply: Reply | None, what: str, ignored: Counter | None = None) -> int:
    """Print a tool's answer (``ignored``: the untrusted packets, said on a timeout); its exit status."""
    if reply is None:
        out = {"ok": False, "timeout": True, "ignored": dict(ignored or {}),
               "text": f"{what}: no {'signed ' if ignored else ''}answer within {args.timeout:g} s"
                       + ignored_text(ignored or Counter())}
        code = EXIT_TIMEOUT
    else:
        out = {"ok": reply.ok, "timeout": False, "text": reply.text, **reply.data}
        code = EXIT_OK if reply.ok else EXIT_REFUSED
    if args.json:
        print(json.dumps(out))
    else:
        print(out["text"] if out["ok"] else f"{'refused' if not out['timeout'] else 'timeout'}: {out['text']}")
    return code
