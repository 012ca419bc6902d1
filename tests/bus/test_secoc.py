"""SecOC-style authenticated command frames (bus/secoc.py): the MAC, the freshness rules and the
receiver's refusals, frame by frame."""
from __future__ import annotations

import hashlib
import hmac
from collections import Counter

import pytest

from bus import secoc
from bus.catalogue import default_catalogue
from bus.frame import Frame
from bus.receiver import Receiver
from bus.transmitter import Transmitter

CAT = default_catalogue()
KEY = bytes.fromhex("000102030405060708090a0b0c0d0e0f")
CONFIG = secoc.SecOcConfig(KEY)


def _rx(config=CONFIG) -> Receiver:
    return Receiver(CAT, Counter(), config)


def _accept(rx: Receiver, msg):
    return rx.accept(msg)


def test_the_mac_is_truncated_hmac_sha256_over_id_pdu_and_full_freshness():
    tx = secoc.sender(CAT, "RW_CMD_X", CONFIG)
    assert isinstance(tx, secoc.Authenticator)
    msg = tx.frame(2, -1234)
    assert msg.arbitration_id == CAT["RW_CMD_X_AUTH"].frame_id == 0x251 and len(msg.data) == 7
    pdu, fv, mac = msg.data[:3], msg.data[3], msg.data[4:]
    assert fv == 1                                            # the first frame: freshness 1, low 8 bits sent
    expected = hmac.new(KEY, b"\x02\x11" + pdu + (1).to_bytes(8, "big"), hashlib.sha256).digest()[:3]
    assert mac == expected                                    # data id = the plain RW_CMD_X id, 0x211
    assert CAT["RW_CMD_X_AUTH"].unpack(msg.data) == (2, -1234, 1)


def test_without_secoc_a_sender_is_the_plain_transmitter():
    tx = secoc.sender(CAT, "RW_CMD_X", None)
    assert isinstance(tx, Transmitter) and tx.frame(2, 5).arbitration_id == 0x211
    assert isinstance(secoc.sender(CAT, "RW_TLM_X", CONFIG), Transmitter)     # not a secured frame


def test_a_genuine_stream_is_accepted_in_the_plain_frames_field_order_across_freshness_wraps():
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_Y", CONFIG)
    for k in range(600):                                      # the 8-bit value wraps twice
        fields = _accept(rx, tx.frame(2, k))
        assert fields == (2, (k + 1) & 0xFF, k)              # (MODE, counter's place, SETPOINT) as RW_CMD_Y
    assert rx.rejects == {} and rx.verifier.last[0x252] == 600
    mtq = secoc.sender(CAT, "MTQ_CMD", CONFIG)
    assert _accept(rx, mtq.frame(80, -80, 3)) == (80, -80, 3, 1)                 # (ON_X, ON_Y, ON_Z, counter)
    pwm = secoc.sender(CAT, "RW_PWM_Z", CONFIG)
    assert _accept(rx, pwm.frame(1023, 1)) == (1023, 1, 1)                       # (DUTY, DIR, counter)


def test_a_spoofed_plain_command_with_a_valid_crc_is_obeyed_without_secoc_and_refused_with_it():
    """The threat model: CAN has no sender authentication, so a node without any key builds a frame
    with a valid CRC and counter. With SecOC off it passes every check; with SecOC on it is refused."""
    spoofer = Transmitter(CAT["RW_CMD_X"])
    forged = spoofer.frame(1, 1023)                            # duty mode, full duty
    plain_rx = Receiver(CAT, Counter())
    assert plain_rx.accept(forged) == (1, 1, 1023) and plain_rx.rejects == {}
    rx = _rx()
    assert rx.accept(forged) is None and rx.rejects == {"unauthenticated": 1}
    pwm = Transmitter(CAT["RW_PWM_X"]).frame(1023, 0)
    mtq = Transmitter(CAT["MTQ_CMD"]).frame(80, 80, 80)
    assert plain_rx.accept(pwm) is not None and plain_rx.accept(mtq) is not None
    assert rx.accept(pwm) is None and rx.accept(mtq) is None and rx.rejects == {"unauthenticated": 3}


def test_a_forged_authenticated_frame_is_refused_and_costs_the_genuine_stream_nothing():
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_X", CONFIG)
    assert _accept(rx, tx.frame(2, 100)) is not None
    spec = CAT["RW_CMD_X_AUTH"]
    guesses = [Frame(spec.frame_id, spec.pack_c(fv, 1, 1023) + b"\x00\x00\x00") for fv in (3, 9)]
    wrong_key = secoc.sender(CAT, "RW_CMD_X", secoc.SecOcConfig(b"\x01" * 16))
    guesses += [wrong_key.frame(1, 1023) for _ in range(5)]
    assert all(_accept(rx, g) is None for g in guesses)
    assert sum(rx.rejects.values()) == len(guesses) and set(rx.rejects) == {"bad_mac", "stale_freshness"}
    assert rx.rejects["bad_mac"] < secoc.BACKOFF_BURST       # fewer than the burst: no back-off
    assert _accept(rx, tx.frame(2, 101)) == (2, 2, 101)       # the next genuine frame: accepted


def test_repeated_mac_failures_back_the_stream_off_to_one_check_a_second():
    """Brute force of the 24-bit MAC: BACKOFF_BURST guesses, then one a second; while backed off the
    genuine frames of that stream are refused too (the cost), other streams not at all."""
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_X", CONFIG)
    other = secoc.sender(CAT, "RW_CMD_Y", CONFIG)
    spec = CAT["RW_CMD_X_AUTH"]
    guesses = [Frame(spec.frame_id, spec.pack_c(fv, 1, 1023) + mac)        # every freshness, a guessed MAC
               for fv in range(256) for mac in (b"\x00\x00\x00", b"\xff\xff\xff")]
    assert all(_accept(rx, g) is None for g in guesses)
    checked = rx.rejects["bad_mac"]
    assert checked == secoc.BACKOFF_BURST
    assert rx.rejects["backoff"] == len(guesses) - checked - rx.rejects["stale_freshness"]
    state = rx.verifier.streams[spec.frame_id]
    assert state.backoffs == 1 and state.tokens == 0
    assert _accept(rx, tx.frame(2, 1)) is None                # the genuine frame: not checked either
    assert _accept(rx, other.frame(2, 1)) is not None         # another stream: untouched
    rx.verifier.tick = secoc.BACKOFF_REFILL_TICKS             # one second later: one check
    assert _accept(rx, guesses[5]) is None and rx.rejects["bad_mac"] == checked + 1
    assert _accept(rx, tx.frame(2, 2)) is None                # spent by the forger again
    rx.verifier.tick = 3 * secoc.BACKOFF_REFILL_TICKS
    assert _accept(rx, tx.frame(2, 3)) == (2, 3, 3)           # a token: the genuine stream is back


def test_a_corrupted_authenticated_frame_is_refused():
    rx, tx = _rx(), secoc.sender(CAT, "MTQ_CMD", CONFIG)
    msg = tx.frame(10, 20, 30)
    for bit in range(8 * len(msg.data)):
        data = bytearray(msg.data)
        data[bit // 8] ^= 1 << (bit % 8)
        assert _accept(rx, Frame(msg.arbitration_id, bytes(data))) is None, bit
        rx.verifier.tick += secoc.BACKOFF_REFILL_TICKS       # one corrupted frame a second: no back-off
    assert "backoff" not in rx.rejects
    assert _accept(rx, msg) == (10, 20, 30, 1)


def test_a_replayed_genuine_frame_is_refused_newest_or_older():
    rx, tx = _rx(), secoc.sender(CAT, "RW_PWM_X", CONFIG)
    recorded = [tx.frame(k, 0) for k in range(1, 41)]
    for msg in recorded:
        assert _accept(rx, msg) is not None
    assert _accept(rx, recorded[-1]) is None                  # the newest again: 256 ahead, stale
    assert rx.rejects == {"stale_freshness": 1}
    assert _accept(rx, recorded[10]) is None                  # an older one: its MAC was over a smaller value
    assert rx.rejects == {"stale_freshness": 1, "bad_mac": 1}
    assert _accept(rx, tx.frame(41, 0)) == (41, 0, 41)        # the genuine stream goes on


def test_a_replay_a_multiple_of_256_frames_old_is_refused_too():
    """The case the 4-bit alive counter cannot tell (a replay whose counter is the next one): the
    MAC is over the full freshness value, so it fails."""
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_Z", CONFIG)
    first = tx.frame(2, 7)
    assert _accept(rx, first) is not None
    for k in range(255):
        assert _accept(rx, tx.frame(2, k)) is not None
    assert _accept(rx, first) is None and rx.rejects == {"bad_mac": 1}   # its low 8 bits are the next ones


def test_lost_frames_are_accepted_within_the_window_and_refused_beyond_it():
    rx, tx = _rx(secoc.SecOcConfig(KEY, window=8)), secoc.sender(CAT, "RW_CMD_X", CONFIG)
    assert _accept(rx, tx.frame(2, 1)) is not None
    for _ in range(7):                                        # 7 lost: a jump of 8, the window
        tx.frame(2, 0)
    assert _accept(rx, tx.frame(2, 2)) == (2, 9, 2) and rx.rejects == {}
    for _ in range(8):                                        # 8 lost: a jump of 9
        tx.frame(2, 0)
    assert _accept(rx, tx.frame(2, 3)) is None and rx.rejects == {"stale_freshness": 1}
    wide = _rx()                                              # the default window: all 8 bits can tell
    tx = secoc.sender(CAT, "RW_CMD_X", CONFIG)
    for _ in range(254):
        tx.frame(2, 0)
    assert _accept(wide, tx.frame(2, 4)) == (2, 255, 4) and wide.verifier.last[0x251] == 255


def test_a_wrong_length_or_non_classic_authenticated_frame_is_counted_as_such():
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_X", CONFIG)
    msg = tx.frame(2, 1)
    assert _accept(rx, Frame(msg.arbitration_id, msg.data[:-1])) is None
    assert rx.rejects == {"wrong_length": 1}
    assert _accept(rx, msg) is not None


def test_an_out_of_range_authenticated_command_moves_the_freshness_but_is_refused():
    rx, tx = _rx(), secoc.sender(CAT, "RW_CMD_X", CONFIG)
    assert _accept(rx, tx.frame(2, 12001)) is None and rx.rejects == {"out_of_range": 1}
    assert _accept(rx, tx.frame(2, 12000)) is not None       # genuine and in sequence


@pytest.mark.parametrize("text, expected", [
    ("", "not a key (empty); expected 32 to 128 hexadecimal digits"),
    ("00112233", "not a key (8 characters)"),
    ("zz" * 16, "not a key (32 characters)"),
    ("0" * 33, "not a key (33 characters)"),
    ("0" * 130, "not a key (130 characters)"),
])
def test_a_bad_hex_key_is_refused_by_name(text, expected):
    with pytest.raises(ValueError, match=r"^where: " + expected.replace("(", r"\(").replace(")", r"\)")):
        secoc.parse_key_hex(text, "where")


def test_key_files(tmp_path):
    good = tmp_path / "key.hex"
    good.write_text(KEY.hex() + "\n")
    good.chmod(0o600)
    assert secoc.load_key_file(good, "k") == KEY
    with pytest.raises(ValueError, match=r"k: .*none\.hex: not found \(expected a file of 32 to 128 hex"):
        secoc.load_key_file(tmp_path / "none.hex", "k")
    good.chmod(0o644)
    with pytest.raises(ValueError, match=r"mode 0644 lets others read or write it; expected mode 0600"):
        secoc.load_key_file(good, "k")
    raw = tmp_path / "raw.bin"
    raw.write_bytes(b"\xff" * 16)
    raw.chmod(0o600)
    with pytest.raises(ValueError, match="is not hex text"):
        secoc.load_key_file(raw, "k")


def test_a_node_cannot_subscribe_to_an_authenticated_frame_directly():
    from bus.host import NodeHost
    from tools.fuzz.frames import NullBus

    class Node:
        name = "sneaky"

        def subscriptions(self):
            return {"RW_CMD_X_AUTH": lambda fields: None}

        def on_sync(self, tick, send):
            pass
    with pytest.raises(ValueError, match="sneaky: subscribes to RW_CMD_X_AUTH; subscribe to the plain frame"):
        NodeHost(NullBus(), CAT, [Node()])
