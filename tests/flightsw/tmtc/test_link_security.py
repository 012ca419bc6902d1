"""Issue 13's attacks on the flight link, each as a test: unsigned peers crowding out the ground, a
second link on a port in use, a validly signed packet from a day ahead; and the vehicle-initiated
(udpout) link and the spacecraft HEARTBEAT of issue 14."""
import select
import socket

import pytest

from flightsw.tmtc import dialect
from flightsw.tmtc.commands import COMMAND_IDS
from flightsw.tmtc.link import MavlinkLink
from flightsw.tmtc.peers import MAX_PEERS
from flightsw.tmtc.signing import TIMESTAMP_UNITS_PER_S, make_parser, reset_parser, wall_timestamp


def hb(c):
    return c.packet(c.mod.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))


def clear_faults(c):
    return c.packet(c.mod.MAVLink_command_long_message(1, 1, COMMAND_IDS["CLEAR_FAULTS"], 0, 0, 0, 0, 0, 0, 0, 0))


def test_unsigned_peers_cannot_push_the_signed_ground_out(env):
    ground = env.client()
    ground.exchange(hb(ground))
    flood = [env.client(key=None, system_id=100 + i) for i in range(MAX_PEERS + 2)]
    wheels = 0
    for _ in range(10):                               # 10 x 40 ticks = 2 s, ADCS_WHEELS at 5 Hz
        for f in flood:
            f.send_raw(hb(f))
        wheels += len(env.of_type(ground.exchange(ticks=40), "ADCS_WHEELS"))
        assert ground.sock.getsockname() in env.link.peers.seen
    assert wheels == 10                               # every one, the flood notwithstanding
    assert len(env.link.peers.seen) <= MAX_PEERS


def test_signed_peers_still_take_turns_when_the_table_is_full(env):
    signed = [env.client(system_id=10 + i) for i in range(MAX_PEERS + 1)]
    for c in signed:
        c.exchange(hb(c), ticks=1)
    seen = set(env.link.peers.seen)
    assert signed[-1].sock.getsockname() in seen and signed[0].sock.getsockname() not in seen


def test_a_second_link_on_a_port_in_use_is_refused(env):
    with pytest.raises(ValueError, match=rf"port {env.link.port} is already in use.*expected a free port"):
        MavlinkLink(env.app, f"udpin:127.0.0.1:{env.link.port}", env.KEY)


def test_a_signed_packet_from_a_day_ahead_is_refused_and_cannot_lock_the_ground_out(env):
    attacker = env.client()                          # holds the key, same stream (link 0, 255/190)
    attacker.mav.signing.timestamp = wall_timestamp() + 86400 * TIMESTAMP_UNITS_PER_S
    msgs = attacker.exchange(clear_faults(attacker))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == attacker.mod.MAV_RESULT_DENIED
    assert env.link.refused == {"future_timestamp": 1}
    ground = env.client()
    msgs = ground.exchange(clear_faults(ground))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == ground.mod.MAV_RESULT_ACCEPTED
    assert env.link.refused == {"future_timestamp": 1}


def test_thirty_seconds_ahead_is_within_the_skew_and_accepted(env):
    c = env.client()
    c.mav.signing.timestamp = wall_timestamp() + 30 * TIMESTAMP_UNITS_PER_S
    msgs = c.exchange(clear_faults(c))
    assert env.of_type(msgs, "COMMAND_ACK")[0].result == c.mod.MAV_RESULT_ACCEPTED


def test_heartbeat_is_a_spacecraft_with_mode_names_for_pymavlink(env):
    from pymavlink import mavutil
    c = env.client()
    c.exchange(hb(c))
    beat = env.of_type(c.exchange(ticks=201), "HEARTBEAT")[-1]
    assert beat.type == c.mod.MAV_TYPE_SPACECRAFT_ORBITER == 45
    assert beat.base_mode & c.mod.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    dialect.register_with_mavutil()
    assert mavutil.mode_string_v10(beat) == "SAFE"


def test_udpout_link_sends_to_a_listening_ground_station_and_answers_it(env):
    """PX4 / ArduPilot SITL style: the ground station listens (here on an ephemeral port), the
    vehicle sends first; the ground answers to where the telemetry came from."""
    mod = dialect.load()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    link = MavlinkLink(env.app, f"udpout:127.0.0.1:{gcs.getsockname()[1]}", env.KEY)
    rx = make_parser(mod, None, 0, 0, None, False)
    try:
        got, src = [], None
        for tick in range(201):
            link.service(tick)
            while select.select([gcs], [], [], 0)[0]:
                data, src = gcs.recvfrom(65536)
                m = rx.parse_char(data)
                while m is not None:
                    got.append(m)
                    m = rx.parse_char(b"")
                reset_parser(rx)
        assert "HEARTBEAT" in {m.get_type() for m in got} and src == ("127.0.0.1", link.port)

        class W:
            def write(self, buf):
                gcs.sendto(bytes(buf), src)
        tx = make_parser(mod, W(), 255, 190, env.KEY, sign_outgoing=True)
        tx.send(mod.MAVLink_command_long_message(1, 1, COMMAND_IDS["CLEAR_FAULTS"], 0, 0, 0, 0, 0, 0, 0, 0))
        acks = []
        for tick in range(201, 205):
            link.service(tick)
            while select.select([gcs], [], [], 0.02)[0]:
                m = rx.parse_char(gcs.recv(65536))
                while m is not None:
                    acks += [m] if m.get_type() == "COMMAND_ACK" else []
                    m = rx.parse_char(b"")
                reset_parser(rx)
        assert acks and acks[0].result == mod.MAV_RESULT_ACCEPTED
    finally:
        link.close()
        gcs.close()


def test_a_signed_param_set_recorded_in_an_earlier_session_is_refused_in_a_new_one(env):
    """Issue 26 item 12: a PARAM_SET signed 37 s ago (in the session of an earlier `adcs sim` with
    the same key) replayed into a new link: within the one-minute new-stream window, but stamped
    before this session started."""
    recorder = env.client()
    recorder.mav.signing.timestamp = wall_timestamp() - 37 * TIMESTAMP_UNITS_PER_S
    old = recorder.packet(recorder.mod.MAVLink_param_set_message(1, 1, b"CTRL_WN", 0.5,
                                                                 recorder.mod.MAV_PARAM_TYPE_REAL32))
    before = env.app.params["CTRL_WN"]
    msgs = recorder.exchange(old)
    assert env.app.params["CTRL_WN"] == before != 0.5
    assert env.link.refused == {"before_session": 1}
    assert env.of_type(msgs, "PARAM_VALUE")[0].param_value == pytest.approx(before)
    fresh = env.client()                              # the same key, signing now: accepted
    fresh.exchange(fresh.packet(fresh.mod.MAVLink_param_set_message(1, 1, b"CTRL_WN", 0.5,
                                                                    fresh.mod.MAV_PARAM_TYPE_REAL32)))
    assert env.app.params["CTRL_WN"] == pytest.approx(0.5)
