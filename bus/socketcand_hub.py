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
"""
from __future__ import annotations

import asyncio
import socket
import threading
import time
from dataclasses import dataclass, field

from bus.arbitration import Arbiter, tick_done_ids
from bus.catalogue import default_catalogue
from bus.frame import Frame
from bus.load import NOMINAL_BITRATE
from bus.nodes import SYNC_ID
from bus.receiver import Receiver

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 29536
HANDSHAKE_PAUSE_S = 0.02        # after the last < ok >, before the first frame (separate TCP segments)
JOIN_HOLD_FRAMES = 4096         # frames held for a client in that pause (a full bus sends ~400 in it)
MAX_BACKLOG_BYTES = 1 << 20     # per client: beyond this, frames to it are dropped and counted
DEFAULT_MAX_CLIENTS = 32        # connections at a time; worst-case memory: 32 MiB of backlog
FULL_GRACE_S, FULL_GRACE_STEPS = 0.5, 10   # at the limit: wait this long for a leaving client first
LOG_FIRST_BAD = 5               # invalid frames logged one by one per client, the rest counted
MAX_COMMAND_BYTES = 256         # a longer command is counted as garbage and skipped
SHUTDOWN_WAIT_S = 1.0           # stop(): how long client handlers get to finish
HUB_BACKLOG_FRAMES = 200       # frames per id carried into the next tick before the hub drops (see below)
IDLE_END_S = 0.05               # a tick holding frames that sees nothing new this long is ended (a run's end)
STREAM_LIMIT_BYTES = 4 * MAX_COMMAND_BYTES   # no ">" within this many bytes: the client is disconnected
HANDSHAKE_TIMEOUT_S = 3.0       # from connecting to raw mode (python-can's client takes milliseconds)
MAX_PENDING_PER_ADDRESS = 4     # connections of one address in their handshake at once
DEFAULT_MAX_PER_ADDRESS = 16    # connections of one address (half the default slots)
MAX_HELD_FRAMES = 8192          # per channel in the arbitration model (about 1.1 s of a full 1 Mbit/s bus)
# A tick's frames go out grouped by sender, the groups in the order of the TICK_DONE each sender ends its
# tick with: the order in which one process runs its hosts in a tick (tools/composition/plant_system.py:
# plant, then flight software), so a lockstep pair logs the bus byte for byte as one process does.
HOST_ORDER = ("TICK_DONE_PLANT", "TICK_DONE_OBC")


@dataclass
class HubStats:
    clients: int = 0            # clients in raw mode now
    connections: int = 0        # connections accepted in all
    frames_in: int = 0          # frames received from clients
    frames_out: int = 0         # frames written to clients
    dropped: int = 0            # frames not written: a client's backlog was full
    to_leaving: int = 0         # frames not written: the client was disconnecting
    bad_commands: int = 0       # unparsable or unknown commands
    bad_frames: int = 0         # sends with an invalid id, DLC or data: not forwarded
    refused: int = 0            # connections refused: max_clients (or max_per_address) already connected
    handshake_timeouts: int = 0  # connections closed: no handshake within handshake_timeout_s
    evicted: int = 0            # connections closed: the oldest in handshake of an address with too many
    held_dropped: int = 0       # frames dropped: the channel's model already held max_held_frames
    per_channel: dict[str, int] = field(default_factory=dict)


class _Client:
    __slots__ = ("writer", "channel", "name", "address", "bad_frames", "dropped", "backlogged", "task", "rank",
                 "done_id", "joining")

    def __init__(self, writer: asyncio.StreamWriter, name: str, address: str) -> None:
        self.writer = writer
        self.channel: str | None = None
        self.name = name
        self.address = address
        self.task: asyncio.Task | None = None
        self.bad_frames = 0             # invalid sends from this client
        self.dropped = 0                # frames to this client dropped (its backlog full)
        self.backlogged = False         # dropping now
        self.rank = len(HOST_ORDER)     # its frames' place in a tick: its TICK_DONE's in HOST_ORDER (else last)
        self.done_id: int | None = None  # the TICK_DONE it sends (a host), if any
        self.joining: list[bytes] | None = None   # frames held for it during the handshake pause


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
        self.max_per_address = max_per_address
        self.handshake_timeout_s = handshake_timeout_s
        self.max_held_frames = max_held_frames
        self._by_address: dict[str, list[_Client]] = {}     # address -> its connections, oldest first
        self._pending: dict[str, list[_Client]] = {}        # address -> its connections in handshake
        self.host = LOOPBACK
        self.port = port
        self.verbose = verbose
        self.max_clients = max_clients
        self.max_backlog_bytes = max_backlog_bytes
        self.stats = HubStats()
        self.arbitration = arbitration
        Arbiter(bitrate, frozenset(), tx_backlog_frames)          # checks the arguments
        self._model_args = (bitrate, tx_backlog_frames)
        cat = default_catalogue()
        self._handshake = tick_done_ids(cat)
        self._rank = {cat[name].frame_id: i for i, name in enumerate(HOST_ORDER)}
        self._sync_spec = cat.by_id[SYNC_ID]
        self.arbiters: dict[str, Arbiter] = {}              # channel -> its model, once it had SYNCs
        self.retired: dict[str, dict] = {}                  # channel -> its model's summary, once it emptied
        self._sync_checks: dict[str, object] = {}
        self._sync_sender: dict[str, _Client] = {}
        self._last_queued: dict[str, float] = {}           # channel -> when it last held a new frame
        self._hosts: dict[str, set[int]] = {}              # channel -> the TICK_DONE ids seen on it
        self._tick_done: dict[str, set[int]] = {}          # channel -> those in the open tick
        self._idle_timers: dict[str, asyncio.TimerHandle] = {}
        self._channels: dict[str, list[_Client]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None
        self._writers: set[asyncio.StreamWriter] = set()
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
            for writer in list(self._writers):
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
        client = _Client(writer, f"{peer[0]}:{peer[1]}" if peer else "?", peer[0] if peer else "?")
        self._evict_oldest_pending(client.address)
        for _ in range(FULL_GRACE_STEPS):     # a client that just hung up (a connection probe) may not be
            if not self._full(client.address):             # processed yet: give it a moment to leave
                break
            await asyncio.sleep(FULL_GRACE_S / FULL_GRACE_STEPS)
        full = self._full(client.address)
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
        self._writers.add(writer)
        self._by_address.setdefault(client.address, []).append(client)
        self._pending.setdefault(client.address, []).append(client)
        self.stats.connections += 1
        self._log(f"{client.name} connected")
        raw = False
        deadline = time.monotonic() + self.handshake_timeout_s
        try:
            writer.write(b"< hi >")
            await writer.drain()
            while True:
                try:
                    if raw:
                        chunk = await reader.readuntil(b">")
                    else:
                        chunk = await asyncio.wait_for(reader.readuntil(b">"), max(0.0, deadline - time.monotonic()))
                except asyncio.TimeoutError:
                    self.stats.handshake_timeouts += 1
                    self._log(f"{client.name} dropped: no handshake within {self.handshake_timeout_s} s")
                    if not writer.transport.is_closing():
                        writer.write(b"< error handshake timeout >")
                    break
                except asyncio.IncompleteReadError:
                    break                                   # the client closed
                except asyncio.LimitOverrunError:
                    self.stats.bad_commands += 1
                    break
                start = chunk.find(b"<")
                if start < 0 or len(chunk) - start > MAX_COMMAND_BYTES:
                    self.stats.bad_commands += 1
                    continue
                words = chunk[start + 1:-1].decode("ascii", "replace").split()
                if not words:
                    self.stats.bad_commands += 1
                    continue
                verb = words[0]
                if raw and verb == "send":
                    self._forward(client, words)
                elif verb == "open" and len(words) == 2 and client.channel is None:
                    client.channel = words[1]
                    writer.write(b"< ok >")
                    await writer.drain()
                elif verb == "rawmode" and client.channel is not None and not raw:
                    writer.write(b"< ok >")
                    await writer.drain()
                    client.joining = []                 # on the bus from its < ok >: what it misses in
                    self._channels.setdefault(client.channel, []).append(client)   # the pause is held
                    raw = True
                    self._pending[client.address].remove(client)
                    self.stats.clients += 1
                    await asyncio.sleep(HANDSHAKE_PAUSE_S)
                    held, client.joining = client.joining, None
                    if held and not writer.transport.is_closing():
                        writer.write(b"".join(held))
                    self._log(f"{client.name} on channel {client.channel} ({self.stats.clients} clients)")
                else:
                    self.stats.bad_commands += 1
                    if not writer.transport.is_closing():     # a client gone: no reply (asyncio would warn)
                        writer.write(b"< error unknown command >")
        except (ConnectionError, OSError, asyncio.CancelledError):
            pass                                    # a client that vanished, or the hub stopping
        finally:
            self._tasks.discard(task)
            self._writers.discard(writer)
            for table in (self._by_address, self._pending):
                others = table.get(client.address, [])
                if client in others:
                    others.remove(client)
                if not others:
                    table.pop(client.address, None)
            if raw:
                if self._sync_sender.get(client.channel) is client:     # the time master left
                    self._end_tick(client.channel)
                    del self._sync_sender[client.channel]          # unmodelled until a SYNC again
                    self._sync_checks.pop(client.channel, None)
                self._channels[client.channel].remove(client)
                self._hosts.get(client.channel, set()).discard(client.done_id)   # a host gone: not waited for
                self.stats.clients -= 1
                if not self._channels[client.channel] and client.channel in self.arbiters:
                    arbiter = self.arbiters.pop(client.channel)     # nobody left to deliver to: let go of
                    self.retired[client.channel] = arbiter.summary()  # what it held, keep its figures
                    self._sync_checks.pop(client.channel, None)
            counts = [f"{n} {what}" for n, what in ((client.bad_frames, "invalid frames not forwarded"),
                                                     (client.dropped, "frames to it dropped (not reading)")) if n]
            self._log(f"{client.name} left" + (f" ({', '.join(counts)})" if counts else ""))
            writer.close()

    def _full(self, address: str) -> tuple[str, bytes] | None:
        """Why a new connection from ``address`` is refused and what it is told (None: it is not)."""
        if len(self._writers) >= self.max_clients:
            return f"{self.max_clients} clients already connected (--max-clients)", b"< error too many clients >"
        if len(self._by_address.get(address, ())) >= self.max_per_address:
            return (f"{self.max_per_address} clients from {address} already connected",
                    f"< error too many clients from {address} >".encode("ascii", "replace"))
        return None

    def _evict_oldest_pending(self, address: str) -> None:
        """A new connection from ``address``: if that address has MAX_PENDING_PER_ADDRESS in their
        handshake already, the oldest of them is closed (a flood of silent ones never holds more)."""
        pending = self._pending.get(address, [])
        if len(pending) >= MAX_PENDING_PER_ADDRESS:
            oldest = pending.pop(0)
            self._by_address[address].remove(oldest)          # its slot is free now, not when it is gone
            self._writers.discard(oldest.writer)
            self.stats.evicted += 1
            self._log(f"{oldest.name} dropped: {MAX_PENDING_PER_ADDRESS} connections from {address} in their "
                      "handshake, a new one came")
            if oldest.task is not None:
                oldest.task.cancel()

    def _forward(self, sender: _Client, words: list[str]) -> None:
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
        if self.arbitration:
            frame_id, payload = int(can_id, 16), bytes.fromhex(data.decode("ascii"))
            if frame_id == SYNC_ID and len(can_id) == 4 and self._is_next_sync(channel, payload):
                self._end_tick(channel)
                self._tick_done[channel] = set()
                self._sync_sender[channel] = sender
                self.arbiters[channel].open_tick(frame_id, payload)
            elif channel in self._sync_sender:
                exempt = frame_id in self._handshake and len(can_id) == 4
                if self.arbiters[channel].held() >= self.max_held_frames:
                    stats.held_dropped += 1
                    if stats.held_dropped == 1 or stats.held_dropped % 100_000 == 0:
                        self._log(f"channel {channel}: {self.max_held_frames} frames held in its tick, frames "
                                  f"dropped ({stats.held_dropped} so far)")
                    return
                self.arbiters[channel].queue(frame_id & 0x7FF, payload, (sender, line, exempt), exempt)
                self._last_queued[channel] = time.monotonic()
                if channel not in self._idle_timers:
                    self._idle_timers[channel] = self._loop.call_later(IDLE_END_S, self._idle_check, channel)
                if not exempt:
                    return
                sender.rank, sender.done_id = self._rank.get(frame_id, sender.rank), frame_id
                self._hosts.setdefault(channel, set()).add(frame_id)
                self._tick_done.setdefault(channel, set()).add(frame_id)
                self._deliver(sender, line, only=self._sync_sender[channel])   # a TICK_DONE: to the time
                return                                   # master at once, to the others in its place in the tick
        self._deliver(sender, line)

    def _is_next_sync(self, channel: str, payload: bytes) -> bool:
        """A SYNC that passes the receivers' checks on this channel (it then ends the tick)."""
        check = self._sync_checks.get(channel)
        if check is None:
            check = self._sync_checks[channel] = Receiver(default_catalogue()).checker(self._sync_spec)
        if check(Frame(SYNC_ID, payload)) is None:
            return False
        if channel not in self.arbiters:
            self.arbiters[channel] = Arbiter(self._model_args[0], self._handshake, self._model_args[1])
        return True

    def _idle_check(self, channel: str) -> None:
        left = self._last_queued.get(channel, 0.0) + IDLE_END_S - time.monotonic()
        if left > 0 and channel in self._sync_sender:
            self._idle_timers[channel] = self._loop.call_later(left, self._idle_check, channel)
            return
        self._idle_timers.pop(channel, None)
        if channel in self._sync_sender and not self._hosts_done(channel):
            return            # a host still works on the tick (a slow process, not a run's end): wait for it
        self._end_tick(channel)

    def _hosts_done(self, channel: str) -> bool:
        """Every host that ever ended a tick on the channel ended the open one (its TICK_DONE is in)."""
        return self._tick_done.get(channel, set()) >= self._hosts.get(channel, set())

    def _end_tick(self, channel: str) -> None:
        arbiter = self.arbiters.get(channel)
        if arbiter is None:
            return
        items = [item for item in arbiter.end_tick() if item is not None]
        items.sort(key=lambda item: item[0].rank)            # stable: queue order within a sender
        master = self._sync_sender.get(channel)
        for sender, line, exempt in items:
            self._deliver(sender, line, master if exempt else None)

    def _deliver(self, sender: _Client, line: bytes, already: _Client | None = None,
                 only: _Client | None = None) -> None:
        """To every client on the sender's channel (or ``only``) but the sender and ``already``."""
        stats = self.stats
        for client in self._channels[sender.channel] if only is None else (only,):
            if client is sender or client is already:
                continue
            if client.joining is not None and len(client.joining) < JOIN_HOLD_FRAMES:
                client.joining.append(line)
                stats.frames_out += 1
                continue
            transport = client.writer.transport
            if transport.is_closing():
                stats.to_leaving += 1
                continue
            if transport.get_write_buffer_size() > self.max_backlog_bytes:
                stats.dropped += 1
                client.dropped += 1
                if not client.backlogged:
                    client.backlogged = True
                    self._log(f"{client.name} is not reading: over {self.max_backlog_bytes} bytes waiting, "
                              "frames to it are dropped")
                continue
            if client.backlogged:
                client.backlogged = False
                self._log(f"{client.name} reads again ({client.dropped} frames to it dropped so far)")
            stats.frames_out += 1
            transport.write(line)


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
