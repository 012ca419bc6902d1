"""Issue 26 item 3: keyless sockets that send the flight's own signed telemetry back to it (a
reflection: validly signed, fresh, but the vehicle's own system id) must not become signed peers
and crowd the signed ground station out."""
import select
import socket

from flightsw.tmtc.peers import MAX_PEERS

REFLECTORS = 10


def hb(c):
    return c.packet(c.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))


class Reflectors:
    """Keyless sockets of one attacker: each sends one unsigned HEARTBEAT to become a peer; every
    datagram any of them receives is then sent back to the link from the next socket in turn, so
    each socket's address is the source of fresh, validly signed packets."""

    def __init__(self, env, heartbeat: bytes, n: int = REFLECTORS) -> None:
        self.link_addr = ("127.0.0.1", env.link.port)
        self.socks = []
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.sendto(heartbeat, self.link_addr)
            self.socks.append(s)
        self.reflected = 0

    def reflect(self) -> None:
        for s in select.select(self.socks, [], [], 0)[0]:
            while select.select([s], [], [], 0)[0]:
                data = s.recv(65536)
                self.socks[self.reflected % len(self.socks)].sendto(data, self.link_addr)
                self.reflected += 1

    def close(self) -> None:
        for s in self.socks:
            s.close()


def signed_share(env, ticks: int = 2000) -> tuple[float, int, int]:
    """(share of the link's messages the signed ground received, messages sent, reflected packets)."""
    ground = env.client()
    ground.exchange(hb(ground))
    keyless = env.client(key=None, system_id=77)
    reflectors = Reflectors(env, hb(keyless))
    try:
        sent0 = env.link.stats["tx_packets"]
        got = 0
        for _ in range(ticks):
            env.link.service(ground.tick)
            ground.tick += 1
            reflectors.reflect()
            if ground.tick % 200 == 0:
                ground.send_raw(hb(ground))            # the ground's 1 Hz heartbeat (in sim time here)
            got += len(ground.drain(0.0))
        got += len(ground.drain(0.05))
        sent = env.link.stats["tx_packets"] - sent0
        return got / sent, sent, reflectors.reflected
    finally:
        reflectors.close()


def test_reflected_signed_telemetry_makes_no_signed_peer_and_the_ground_keeps_its_telemetry(env):
    share, sent, reflected = signed_share(env)
    assert reflected > sent                           # the attack ran: every reflector sent packets back
    assert share >= 0.99, f"the signed ground got {share:.1%} of {sent} messages"
    assert not any(signed for addr, (_t, signed) in env.link.peers.seen.items()
                   if addr != env.clients[0].sock.getsockname())
    assert len(env.link.peers.seen) <= MAX_PEERS
    assert env.link.malformed["own_system_id"] > 0


def test_the_grounds_signed_packets_replayed_from_other_sockets_make_no_signed_peer(env):
    """The other half of the rule: a copy of the ground's own signed packet (its stream timestamp
    not newer than the last one from that link id) is a replay, never a signed peer."""
    ground = env.client()
    beat = hb(ground)
    ground.exchange(beat)
    copies = [env.client(key=None) for _ in range(REFLECTORS)]
    for c in copies:
        c.exchange(beat, ticks=1)
    assert env.link.peers.seen[ground.sock.getsockname()][1] is True
    assert not any(env.link.peers.seen.get(c.sock.getsockname(), (0, False))[1] for c in copies)
