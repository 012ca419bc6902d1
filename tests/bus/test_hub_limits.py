"""The hub's bounds against a hostile local client (issue 26): silent connections hold no slot
(handshake deadline, eviction of the oldest in handshake, a limit per address), and a flood into a
tick that never ends holds a bounded number of frames (the memory claim, measured)."""
from __future__ import annotations

import socket
import time
import tracemalloc

import pytest

from bus.catalogue import default_catalogue
from bus.socketcand_hub import LOOPBACK, MAX_HELD_FRAMES, MAX_PENDING_PER_ADDRESS, SocketcandHub
from bus.transport import open_bus
from tests.bus.test_socketcand_hub import drain, frame, raw_client, until


def silent(port: int, source: str = LOOPBACK) -> socket.socket:
    """A TCP connection that never says a word."""
    s = socket.socket()
    s.settimeout(5.0)
    s.bind((source, 0))
    s.connect((LOOPBACK, port))
    return s


def client(hub):
    return open_bus("socketcand", "can0", host=LOOPBACK, port=hub.port, tcp_tune=True)


def test_32_silent_connections_no_longer_lock_the_real_clients_out():
    """Before: 32 silent TCP connections took every slot, and every real client was told
    "too many clients" for as long as they stayed."""
    with SocketcandHub() as hub:
        quiet = [silent(hub.port) for _ in range(32)]
        try:
            assert until(lambda: hub.stats.evicted + hub.stats.handshake_timeouts >= 32 - MAX_PENDING_PER_ADDRESS,
                         30.0), hub.stats
            assert len(hub.admission.writers) <= MAX_PENDING_PER_ADDRESS                  # the oldest evicted
            a, b = client(hub), client(hub)
            try:
                assert hub.wait_clients(2, 5.0)
                a.send(frame(26))
                assert int.from_bytes(drain(b, 1)[0].data, "little") == 26
            finally:
                a.shutdown()
                b.shutdown()
            assert hub.stats.refused == 0
        finally:
            for s in quiet:
                s.close()


def test_a_connection_without_handshake_is_dropped_at_the_deadline(capsys):
    with SocketcandHub(verbose=True, handshake_timeout_s=0.3) as hub:
        with silent(hub.port) as s:
            assert s.recv(64) == b"< hi >"
            assert s.recv(64) == b"< error handshake timeout >"
            assert s.recv(64) == b""                                    # and closed
        with raw_client(hub.port) as speaking:                          # one that speaks stays
            time.sleep(0.5)
            speaking.sendall(b"< send 123 1 00 >")
            assert until(lambda: hub.stats.frames_in == 1)
        assert hub.stats.handshake_timeouts == 1
    assert "dropped: no handshake within 0.3 s" in capsys.readouterr().out


def test_connections_are_limited_per_address():
    with SocketcandHub(max_per_address=2) as hub:
        with raw_client(hub.port), raw_client(hub.port):
            assert hub.wait_clients(2, 2.0)
            with silent(hub.port) as third:
                assert third.recv(64) == b"< error too many clients from 127.0.0.1 >"
            with silent(hub.port, "127.0.0.2") as other:                # another address is let in
                assert other.recv(64) == b"< hi >"
            assert hub.stats.refused == 1


def _sync(tick: int) -> bytes:
    data = default_catalogue()["SYNC"].message(tick).data
    return f"< send 080 5 {' '.join(f'{b:02X}' for b in data)} >".encode()


def test_a_flood_into_a_tick_that_never_ends_holds_a_bounded_number_of_frames():
    """One valid SYNC(0) on a private channel, then 60,000 frames and no SYNC: the tick never ends.
    Before, the model held every frame (about 0.3 KiB each: 18 MiB here, 179 MB after 378 k) and kept
    them after the client left; now at most MAX_HELD_FRAMES, the rest dropped and counted."""
    n = 60_000
    line = b"< send 123 8 01 02 03 04 05 06 07 08 >"
    tracemalloc.start()
    try:
        with SocketcandHub() as hub:
            before = tracemalloc.get_traced_memory()[0]
            with raw_client(hub.port, "private") as flooder, raw_client(hub.port, "private") as listener:
                assert hub.wait_clients(2, 2.0)
                flooder.sendall(_sync(0))
                flooder.sendall(line * n)
                assert until(lambda: hub.stats.frames_in == n + 1, 120.0)
                held = hub.arbiters["private"].held()
                grown = tracemalloc.get_traced_memory()[0] - before
                assert held <= MAX_HELD_FRAMES
                assert hub.stats.held_dropped > 0
                assert grown < MAX_HELD_FRAMES * 1024, grown              # 8 MiB: the bound, with room
                listener.close()
                flooder.close()
                assert until(lambda: "private" in hub.retired)                  # let go of what it held
            assert "private" not in hub.arbiters
            left = tracemalloc.get_traced_memory()[0] - before
            assert left < 2 << 20, (grown, left)
    finally:
        tracemalloc.stop()
