"""The socketcand hub with python-can's own socketcand client: handshake, bus semantics (no echo
to the sender, one order for everyone), no loss under a burst, garbage counted not fatal."""
import logging
import socket

import can
import pytest

from bus.socketcand_hub import LOOPBACK, SocketcandHub
from bus.transport import open_bus

BURST = 5000
logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)


@pytest.fixture
def hub():
    with SocketcandHub() as h:
        yield h


def client(hub, channel="can0"):
    return open_bus("socketcand", channel, host=LOOPBACK, port=hub.port, tcp_tune=True)


def frame(i, frame_id=0x123, extended=False):
    return can.Message(arbitration_id=frame_id, data=i.to_bytes(4, "little"), is_extended_id=extended)


def drain(bus, n, timeout=2.0):
    out = []
    while len(out) < n and (msg := bus.recv(timeout)) is not None:
        out.append(msg)
    return out


def test_frames_reach_every_other_client_in_order_never_the_sender(hub):
    a, b, c = client(hub), client(hub), client(hub)
    try:
        assert hub.wait_clients(3, 2.0)
        for i in range(50):
            a.send(frame(i))
        for rx in (b, c):
            got = drain(rx, 50)
            assert [int.from_bytes(m.data, "little") for m in got] == list(range(50))
            assert all(m.arbitration_id == 0x123 and not m.is_extended_id and m.dlc == 4 for m in got)
        b.send(frame(7, 0x1ABCDEF, extended=True))
        ext = drain(a, 1)[0]
        assert ext.is_extended_id and ext.arbitration_id == 0x1ABCDEF
        assert drain(c, 1)[0].arbitration_id == 0x1ABCDEF
        assert a.recv(0.05) is None and b.recv(0.05) is None      # no echo
    finally:
        for bus in (a, b, c):
            bus.shutdown()


def test_channels_are_separate_and_empty_frames_pass(hub):
    a, b, other = client(hub), client(hub), client(hub, "can1")
    try:
        assert hub.wait_clients(3, 2.0)
        a.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
        msg = drain(b, 1)[0]
        assert msg.arbitration_id == 0x080 and msg.dlc == 0
        assert other.recv(0.05) is None
    finally:
        for bus in (a, b, other):
            bus.shutdown()


def test_a_burst_arrives_complete(hub):
    a, b = client(hub), client(hub)
    try:
        assert hub.wait_clients(2, 2.0)
        for i in range(BURST):
            a.send(frame(i))
        got = drain(b, BURST)
        assert [int.from_bytes(m.data, "little") for m in got] == list(range(BURST))
        assert hub.stats.dropped == 0 and hub.stats.frames_in == BURST
    finally:
        a.shutdown()
        b.shutdown()


def test_garbage_is_counted_and_the_hub_keeps_serving(hub):
    with socket.create_connection((LOOPBACK, hub.port), timeout=2.0) as s:
        assert s.recv(64) == b"< hi >"
        s.sendall(b"< open can0 >")
        assert s.recv(64) == b"< ok >"
        s.sendall(b"< rawmode >")
        assert s.recv(64) == b"< ok >"
        s.sendall(b"< send 12 1 >< send 123 2 1 >< send 123 1 zz >< bogus >")
        b = client(hub)
        try:
            assert hub.wait_clients(2, 2.0)
            s.sendall(b"< send 123 2 a b >")
            msg = drain(b, 1)[0]
            assert bytes(msg.data) == b"\x0a\x0b"
            assert hub.stats.bad_frames == 3 and hub.stats.bad_commands == 1
        finally:
            b.shutdown()


def test_binds_to_loopback_only():
    with pytest.raises(ValueError, match="loopback"):
        SocketcandHub("0.0.0.0")


def test_wait_readable_wakes_on_a_frame_and_times_out_without(hub, monkeypatch):
    """What woke the wait is read from select's answer, not from the wall clock."""
    import select
    import threading
    from bus import transport
    answers = []
    real_select = select.select

    def spy(r, w, x, timeout):
        answers.append((timeout, real_select(r, w, x, timeout)[0]))
        return answers[-1][1], [], []
    monkeypatch.setattr(transport.select, "select", spy)
    a, b = client(hub), client(hub)
    try:
        assert hub.wait_clients(2, 2.0)
        transport.wait_readable([b], 0.05)
        assert answers == [(0.05, [])]                       # nothing came: select timed out
        waiter = threading.Thread(target=transport.wait_readable, args=([b], 60.0))
        waiter.start()
        a.send(frame(1))
        waiter.join()
        assert answers[1][0] == 60.0 and len(answers[1][1]) == 1   # woken by the frame, not the timeout
        assert b.recv(0) is not None
    finally:
        a.shutdown()
        b.shutdown()


def raw_client(port, channel="can0", rcvbuf=None):
    """A socketcand client by hand, in raw mode (it reads only when the test says so)."""
    s = socket.socket()
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(5.0)
    s.connect((LOOPBACK, port))
    assert s.recv(64) == b"< hi >"
    s.sendall(f"< open {channel} >".encode())
    assert s.recv(64) == b"< ok >"
    s.sendall(b"< rawmode >")
    assert s.recv(64) == b"< ok >"
    return s


def until(condition, timeout=10.0):
    """Wait for the hub's thread to catch up (a synchronisation, not a measurement)."""
    import time
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


INVALID_SENDS = [b"< send -01 1 00 >", b"< send FFF 1 00 >", b"< send 800 1 00 >", b"< send 0x1 1 00 >",
                 b"< send 1_0 1 00 >", b"< send 20000000 1 00 >", b"< send 123 9 0 1 2 3 4 5 6 7 8 >",
                 b"< send 123 1 +f >", b"< send 123 1 100 >", b"< send 12345 1 00 >", b"< send 123 -1 >"]


def test_invalid_ids_are_not_forwarded_but_counted_and_logged(capsys):
    with SocketcandHub(verbose=True) as hub:
        with raw_client(hub.port) as s:
            b = client(hub)
            try:
                assert hub.wait_clients(2, 2.0)
                s.sendall(b"".join(INVALID_SENDS) + b"< send 7FF 1 1 >< send 1FFFFFFF 0 >")
                got = drain(b, 2)
                assert [(m.arbitration_id, m.is_extended_id) for m in got] == [(0x7FF, False), (0x1FFFFFFF, True)]
                assert b.recv(0.05) is None
                assert hub.stats.bad_frames == len(INVALID_SENDS) and hub.stats.frames_in == 2
            finally:
                b.shutdown()
        assert until(lambda: hub.stats.clients == 0)
    out = capsys.readouterr().out
    assert "invalid frame not forwarded: < send -01 1 00 >" in out and "further ones counted only" in out
    assert f"({len(INVALID_SENDS)} invalid frames not forwarded)" in out


def test_clients_beyond_the_limit_are_refused_and_logged(capsys):
    with SocketcandHub(verbose=True, max_clients=2) as hub:
        a, b = client(hub), client(hub)
        try:
            assert hub.wait_clients(2, 2.0)
            with socket.create_connection((LOOPBACK, hub.port), timeout=5.0) as third:
                assert third.recv(64) == b"< error too many clients >"
                assert third.recv(64) == b""                      # and closed
            assert hub.stats.refused == 1 and hub.stats.clients == 2
            a.send(frame(3))
            assert int.from_bytes(drain(b, 1)[0].data, "little") == 3   # the two admitted keep working
        finally:
            a.shutdown()
            b.shutdown()
    assert "refused: 2 clients already connected" in capsys.readouterr().out


def test_a_client_that_does_not_read_costs_a_bounded_backlog(capsys):
    n = 60_000
    line = b"< send 123 8 1 2 3 4 5 6 7 8 >"
    with SocketcandHub(verbose=True, max_backlog_bytes=16 << 10) as hub:
        with raw_client(hub.port, rcvbuf=4096) as sleeper, raw_client(hub.port) as sender:
            assert hub.wait_clients(2, 2.0)
            sender.sendall(line * n)
            assert until(lambda: hub.stats.frames_in == n, 60.0)
            stats = hub.stats
            assert stats.dropped > 0 and stats.dropped + stats.frames_out == n
            waiting = hub.channels.clients["can0"][0].writer.transport.get_write_buffer_size()
            assert waiting <= (16 << 10) + 64                   # the bound, plus at most one frame line
    assert "is not reading: over 16384 bytes waiting" in capsys.readouterr().out
