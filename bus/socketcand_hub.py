"""A socketcand-protocol hub on 127.0.0.1: a software CAN bus between processes.

Each TCP client (python-can's ``socketcand`` interface: ``can.Bus(interface="socketcand",
channel="can0", host="127.0.0.1", port=P)``) opens a channel in raw mode; every frame a client
sends is forwarded to every other client on the same channel, never back to the sender (a
CAN controller does not receive its own frames), in the order the hub received them. One
event loop handles every client, so all clients see one global frame order, as on a bus.

Protocol subset (what python-can's client speaks; socketcand's own daemon speaks more):

    hub -> client   < hi >                       on connect
    client -> hub   < open CHANNEL >             hub: < ok >
    client -> hub   < rawmode >                  hub: < ok >, then a short pause (the client
                                                 reads its handshake replies with one recv each);
                                                 frames sent in the pause are held and follow it
    client -> hub   < send ID DLC B0 B1 ... >    ID 3 hex digits (11 bit) or 8 (29 bit)
    hub -> client   < frame ID SECS.USECS DATAHEX >

Bounds, so that no client can make the hub grow without limit or forward what no bus carries:
- a ``send`` is forwarded only with a valid identifier (3 hex digits up to 7FF, or 8 up to
  1FFFFFFF), a DLC 0..8 matching its 1-2 hex digit bytes; anything else is dropped and counted
  (``bad_frames``) and logged (the first ``LOG_FIRST_BAD`` per client, then a count when it leaves);
- at most ``max_clients`` connections at a time (default ``DEFAULT_MAX_CLIENTS``): one more is
  told ``< error too many clients >``, closed, counted (``refused``) and logged; at most
  ``max_per_address`` of them from one address (``< error too many clients from ADDRESS >``);
- a connection must finish the handshake (``< open >``, ``< rawmode >``) within
  ``handshake_timeout_s`` (default ``HANDSHAKE_TIMEOUT_S``, 3 s) of connecting, else it is told
  ``< error handshake timeout >`` and closed (``handshake_timeouts``); and at most
  ``MAX_PENDING_PER_ADDRESS`` connections of one address may be in their handshake at a time: one
  more evicts the oldest of them (``evicted``). So silent connections hold no slot for long and a
  flood of them never locks out a client that speaks (before: 32 silent connections held every
  slot for good);
- a client that does not read is not allowed to stall the others or fill memory: beyond
  ``max_backlog_bytes`` (default 1 MiB, about 25,000 frames, 3 s of a full 1 Mbit/s bus) of
  unsent output its frames are dropped and counted (``dropped``), logged when it starts and
  stops, and the receivers' alive counters then report them as skipped frames;
- at most ``max_held_frames`` (default ``MAX_HELD_FRAMES``) frames wait per channel in the
  arbitration model (a tick's and those carried to the next); beyond, a frame is dropped and counted
  (``held_dropped``) and the log says so: a SYNC then a flood, whose tick never ends, used to hold
  every frame (84 -> 179 MB in 20 s for 378 k frames, kept after the clients left). A channel
  whose last client leaves drops what it held.
Worst case, all bounds full: ``max_clients`` x 1 MiB of backlog + channels x ``MAX_HELD_FRAMES``
held frames (about 0.3 KiB each: 2.4 MiB a channel).
Bound to loopback only.

Arbitration (bus/arbitration.py, on unless ``arbitration=False`` / ``adcs bus hub --no-arbitration``):
once a channel carries a valid SYNC (length, CRC, the next tick: the receivers' check), it is
modelled at ``bitrate`` in bus/contract.py's ticks. Each valid SYNC ends the tick: the frames of the
tick that won arbitration go out, grouped by sender (``HOST_ORDER``) and in the order they came
within a sender, then the SYNC itself. TICK_DONE frames go to the time master at once (the lockstep
master needs them before it can end the tick), to the others in their place, and are charged in
their tick; extended, remote and other frames outside the catalogue's time frames are modelled as
standard frames of their data. Before the first SYNC, and after the client that sent the SYNCs
left (the tick it opened is delivered then), frames are forwarded at once. No SYNC follows a
run's last tick, so a tick holding frames that sees no new frame for ``IDLE_END_S`` of wall time
is ended then, once every host that ended a tick before sent its TICK_DONE for this one (so a
process that a loaded machine holds up 50 ms does not split a tick).
The hub sees ticks through TCP: in real time a process that lags sends several ticks' frames in a
burst, and asyncio reads one connection's buffered commands before the time master's SYNCs
(measured: 127 frames in one tick of a 2 s real-time pair), so the hub carries up to
``HUB_BACKLOG_FRAMES`` per id (one second of the 5 ms encoder frames) before it drops, instead of
a controller's 3: such a burst is delayed, in order, never lost.

The parts: bus/hub_session.py (a connection's record and its conversation), bus/hub_admission.py
(the connection limits), bus/hub_channels.py (who is on a channel, delivery within the flood limits),
bus/hub_ticks.py (the ticks on the arbitration model), bus/hub_stats.py (the counters); this module
checks each ``send``, wires the parts and runs them (in a thread or the caller's).
"""
from __future__ import annotations

import asyncio
import socket
import threading
import time

from bus.arbitration import Arbiter
from bus.catalogue import default_catalogue
from bus.hub_admission import MAX_PENDING_PER_ADDRESS, HubAdmission  # noqa: F401 (a bound named above)
from bus.hub_channels import HubChannels
from bus.hub_session import MAX_COMMAND_BYTES, HubClient, HubSession
from bus.hub_stats import HubStats
from bus.hub_ticks import HubTicks
from bus.load import NOMINAL_BITRATE

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 29536
MAX_BACKLOG_BYTES = 1 << 20     # per client: beyond this, frames to it are dropped and counted
DEFAULT_MAX_CLIENTS = 32        # connections at a time; worst-case memory: 32 MiB of backlog
LOG_FIRST_BAD = 5               # invalid frames logged one by one per client, the rest counted
SHUTDOWN_WAIT_S = 1.0           # stop(): how long client handlers get to finish
HUB_BACKLOG_FRAMES = 200       # frames per id carried into the next tick before the hub drops (see below)
STREAM_LIMIT_BYTES = 4 * MAX_COMMAND_BYTES   # no ">" within this many bytes: the client is disconnected
HANDSHAKE_TIMEOUT_S = 3.0       # from connecting to raw mode (python-can's client takes milliseconds)
DEFAULT_MAX_PER_ADDRESS = 16    # connections of one address (half the default slots)
MAX_HELD_FRAMES = 8192          # per channel in the arbitration model (about 1.1 s of a full 1 Mbit/s bus)


HEX = frozenset("0123456789abcdefABCDEF")
ID_LIMITS = {3: 0x7FF, 8: 0x1FFFFFFF}   # digits -> largest identifier: 11-bit standard, 29-bit extended


def _is_hex(text: str, max_digits: int) -> bool:
    return 0 < len(text) <= max_digits and all(c in HEX for c in text)


def _parse_send(body: list[str]) -> tuple[bytes, bytes] | None:
    """``send ID DLC B...`` -> the ``ID`` and data hex of the frame line, or None if malformed:
    the id must be 3 hex digits up to 7FF or 8 up to 1FFFFFFF, the DLC one hex digit 0..8 equal
    to the number of data bytes, each byte 1 or 2 hex digits (what python-can's client sends)."""
    if len(body) < 3:
        return None
    can_id, dlc_text, data = body[1], body[2], body[3:]
    if len(can_id) not in ID_LIMITS or not _is_hex(can_id, 8) or int(can_id, 16) > ID_LIMITS[len(can_id)]:
        return None
    if not _is_hex(dlc_text, 1) or int(dlc_text, 16) != len(data) or len(data) > 8:
        return None
    if not all(_is_hex(b, 2) for b in data):
        return None
    payload = bytes(int(b, 16) for b in data)
    return f"{can_id.upper()} ".encode("ascii"), payload.hex().encode("ascii")


class SocketcandHub:
    """The hub; ``start()`` runs it in a background thread (tests), ``run()`` in the caller's."""

    def __init__(self, host: str = LOOPBACK, port: int = 0, verbose: bool = False,
                 max_clients: int = DEFAULT_MAX_CLIENTS, max_backlog_bytes: int = MAX_BACKLOG_BYTES,
                 arbitration: bool = True, bitrate: int = NOMINAL_BITRATE,
                 tx_backlog_frames: int = HUB_BACKLOG_FRAMES, max_per_address: int = DEFAULT_MAX_PER_ADDRESS,
                 handshake_timeout_s: float = HANDSHAKE_TIMEOUT_S, max_held_frames: int = MAX_HELD_FRAMES) -> None:
        if host not in (LOOPBACK, "localhost"):
            raise ValueError(f"the hub binds to loopback only ({LOOPBACK}), not {host!r}")
        if min(max_clients, max_backlog_bytes, max_per_address, max_held_frames) < 1 or not handshake_timeout_s > 0:
            raise ValueError(f"max_clients {max_clients}, max_backlog_bytes {max_backlog_bytes}, max_per_address "
                             f"{max_per_address}, max_held_frames {max_held_frames}: expected >= 1; "
                             f"handshake_timeout_s {handshake_timeout_s}: expected > 0")
        self.host = LOOPBACK
        self.port = port
        self.verbose = verbose
        self.max_clients, self.max_per_address = max_clients, max_per_address
        self.max_backlog_bytes = max_backlog_bytes
        self.handshake_timeout_s = handshake_timeout_s
        self.max_held_frames = max_held_frames
        self.stats = HubStats()
        self.arbitration = arbitration
        Arbiter(bitrate, frozenset(), tx_backlog_frames)          # checks the arguments
        cat = default_catalogue()
        self.admission = HubAdmission(max_clients, max_per_address, self.stats, self._log)
        self.channels = HubChannels(max_backlog_bytes, self.stats, self._log)
        self.ticks = HubTicks(bitrate, tx_backlog_frames, cat, max_held_frames, self.channels.deliver, self.stats,
                              self._log)
        self.arbiters, self.retired = self.ticks.arbiters, self.ticks.retired   # channel -> model, summary
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None
        self._tasks: set[asyncio.Task] = set()

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self, timeout: float = 5.0) -> int:
        """Serve in a daemon thread; returns the bound port (``port=0`` picks a free one)."""
        self._thread = threading.Thread(target=self._run_in_thread, name="socketcand-hub", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise TimeoutError("socketcand hub did not start")
        if self._error is not None:
            raise self._error
        return self.port

    def _run_in_thread(self) -> None:
        try:
            self.run()
        except Exception:            # kept in self._error for start() / running(); no thread traceback
            pass

    def running(self) -> bool:
        """True while the hub started by ``start()`` serves."""
        return self._thread is not None and self._thread.is_alive()

    def run(self) -> None:
        """Serve until ``stop()`` (or KeyboardInterrupt in the caller's thread)."""
        try:
            asyncio.run(self._main())
        except BaseException as exc:     # reported by start(); re-raised here too
            self._error = exc
            self._ready.set()
            if not isinstance(exc, (KeyboardInterrupt, asyncio.CancelledError)):
                raise

    def stop(self, timeout: float = 5.0) -> None:
        loop, stopped = self._loop, self._stopped
        if loop is not None and stopped is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(stopped.set)
            except RuntimeError:
                pass
        if self._thread is not None:
            self._thread.join(timeout)

    def __enter__(self) -> "SocketcandHub":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def wait_clients(self, n: int, timeout: float) -> bool:
        """True once at least ``n`` clients are in raw mode (on any channel)."""
        deadline = time.monotonic() + timeout
        while self.stats.clients < n:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.01)
        return True

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stopped = asyncio.Event()
        self._server = await asyncio.start_server(self._serve, self.host, self.port,
                                                  reuse_address=True, limit=STREAM_LIMIT_BYTES)
        self.port = self._server.sockets[0].getsockname()[1]
        self._ready.set()
        try:
            await self._stopped.wait()
        finally:
            self._server.close()
            for writer in list(self.admission.writers):
                writer.close()                      # their handlers see end of stream and return
            if self._tasks:
                await asyncio.wait(list(self._tasks), timeout=SHUTDOWN_WAIT_S)
            await self._server.wait_closed()

    # -- one client ----------------------------------------------------------------------------
    def _log(self, text: str) -> None:
        if self.verbose:
            print(f"hub: {text}", flush=True)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        sock = writer.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        peer = writer.get_extra_info("peername")
        client = HubClient(writer, f"{peer[0]}:{peer[1]}" if peer else "?", peer[0] if peer else "?")
        full = await self.admission.refusal(client.address)
        if full:
            self.stats.refused += 1
            self._log(f"{client.name} refused: {full[0]}")
            try:
                writer.write(full[1])
                await asyncio.wait_for(writer.drain(), SHUTDOWN_WAIT_S)
            except (ConnectionError, OSError, asyncio.TimeoutError):
                pass
            writer.close()
            return
        task = client.task = asyncio.current_task()
        self._tasks.add(task)
        self.admission.admit(client)
        self.stats.connections += 1
        self._log(f"{client.name} connected")
        session = HubSession(client, reader, self.handshake_timeout_s, self.stats, self._log, self._forward,
                             self._join)
        try:
            await session.run()
        except (ConnectionError, OSError, asyncio.CancelledError):
            pass                                    # a client that vanished, or the hub stopping
        finally:
            self._tasks.discard(task)
            self.admission.release(client)
            if session.raw:
                self.ticks.master_left(client)
                self.ticks.host_left(client, self.channels.leave(client))
                self.stats.clients -= 1
            counts = [f"{n} {what}" for n, what in ((client.bad_frames, "invalid frames not forwarded"),
                                                     (client.dropped, "frames to it dropped (not reading)")) if n]
            self._log(f"{client.name} left" + (f" ({', '.join(counts)})" if counts else ""))
            writer.close()

    def _join(self, client: HubClient) -> None:
        """``client`` is in raw mode: on its channel, out of its handshake."""
        self.channels.join(client)
        self.admission.handshake_done(client)
        self.stats.clients += 1

    def _forward(self, sender: HubClient, words: list[str]) -> None:
        parsed = _parse_send(words)
        if parsed is None:
            self.stats.bad_frames += 1
            sender.bad_frames += 1
            if sender.bad_frames <= LOG_FIRST_BAD:
                self._log(f"{sender.name}: invalid frame not forwarded: < {' '.join(words)[:80]} > (expected "
                          "< send ID DLC B... >, ID 3 hex digits <= 7FF or 8 <= 1FFFFFFF, DLC 0..8 = bytes)"
                          + ("; further ones counted only" if sender.bad_frames == LOG_FIRST_BAD else ""))
            return
        can_id, data = parsed
        line = b"< frame " + can_id + f"{time.time():.6f} ".encode("ascii") + data + b" >"
        stats = self.stats
        stats.frames_in += 1
        channel = sender.channel
        stats.per_channel[channel] = stats.per_channel.get(channel, 0) + 1
        if self.arbitration and self.ticks.offer(sender, can_id, data, line):
            return
        self.channels.deliver(sender, line)


def serve(port: int = DEFAULT_PORT, verbose: bool = True, max_clients: int = DEFAULT_MAX_CLIENTS,
          arbitration: bool = True) -> None:
    """Run a hub until interrupted (``adcs bus hub``); OSError if the port cannot be had.

    The banner is printed once the port is bound, so it never announces a hub that is not there.
    """
    hub = SocketcandHub(LOOPBACK, port, verbose=verbose, max_clients=max_clients, arbitration=arbitration)
    port = hub.start()
    print(f"socketcand hub on {LOOPBACK}:{port} (python-can: interface=socketcand, host={LOOPBACK}, "
          f"port={port}, channel=<any>); at most {max_clients} clients, {hub.max_backlog_bytes} bytes of "
          "backlog each; Ctrl-C stops it", flush=True)
    try:
        while hub.running():
            hub._thread.join(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        hub.stop()
    s = hub.stats
    print(f"hub stopped: {s.connections} connections ({s.refused} refused), {s.frames_in} frames in, "
          f"{s.frames_out} out, {s.dropped} dropped, {s.to_leaving} to leaving clients, {s.bad_frames} invalid "
          f"frames, {s.bad_commands} bad commands, {s.handshake_timeouts} handshake timeouts, {s.evicted} evicted "
          f"in handshake, {s.held_dropped} frames dropped at the model's bound", flush=True)
    for channel, m in {**hub.retired, **{c: a.summary() for c, a in hub.arbiters.items()}}.items():
        print(f"hub: channel {channel}: bus load {m['bus_load_pct']} % of {m['bitrate']} bit/s over {m['ticks']} "
              f"ticks, {m['frames_delayed']} frames delayed, {m['frames_dropped']} dropped at their sender", flush=True)
