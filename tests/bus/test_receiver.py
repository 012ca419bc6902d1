"""Every bad-frame reason is injected, counted under its name, and the frame dropped."""
import can
import pytest

from bus.integrity import RESYNC_FRAMES
from bus.receiver import REASONS, Receiver
from bus.transmitter import Transmitter


@pytest.fixture
def rx(catalogue):
    return Receiver(catalogue)


def enc_frames(catalogue, n):
    tx = Transmitter(catalogue["RW_ENC_X"])
    return [tx.frame(100 + i, 1) for i in range(n)]


def test_good_frames_pass(rx, catalogue):
    for msg in enc_frames(catalogue, 300):          # the 8-bit counter wraps on the way
        assert rx.accept(msg) is not None
    assert rx.accepted == 300 and not rx.rejects


def test_unknown_id(rx):
    assert rx.accept(can.Message(arbitration_id=0x7EF, data=b"\x00", is_extended_id=False)) is None
    assert rx.rejects == {"unknown_id": 1}


def test_not_classic(rx):
    assert rx.accept(can.Message(arbitration_id=0x121, data=b"\x00" * 4, is_extended_id=True)) is None
    assert rx.accept(can.Message(arbitration_id=0x121, is_remote_frame=True, dlc=4, is_extended_id=False)) is None
    assert rx.rejects == {"not_classic": 2}


@pytest.mark.parametrize("data_len", [0, 3, 5, 8])
def test_wrong_length(rx, catalogue, data_len):
    good = enc_frames(catalogue, 1)[0]
    data = (bytes(good.data) + b"\x00" * 8)[:data_len]
    assert rx.accept(can.Message(arbitration_id=good.arbitration_id, data=data, is_extended_id=False)) is None
    assert rx.rejects == {"wrong_length": 1}


def test_bad_crc_on_any_bit_flip(rx, catalogue):
    good = enc_frames(catalogue, 1)[0]
    for bit in range(32):
        data = bytearray(good.data)
        data[bit // 8] ^= 1 << (bit % 8)
        assert rx.accept(can.Message(arbitration_id=good.arbitration_id, data=data, is_extended_id=False)) is None
    assert rx.rejects == {"bad_crc": 32}


def test_frame_under_another_id_fails_its_crc(rx, catalogue):
    good = enc_frames(catalogue, 1)[0]
    moved = can.Message(arbitration_id=catalogue["RW_ENC_Y"].frame_id, data=good.data, is_extended_id=False)
    assert rx.accept(moved) is None and rx.rejects == {"bad_crc": 1}


def test_repeated_counter(rx, catalogue):
    a, b = enc_frames(catalogue, 2)
    assert rx.accept(a) is not None
    assert rx.accept(a) is None
    assert rx.rejects == {"counter_repeated": 1}
    assert rx.accept(b) is not None


def test_skipped_counter_drops_then_resynchronises(rx, catalogue):
    f = enc_frames(catalogue, 5)
    assert rx.accept(f[0]) is not None
    assert rx.accept(f[2]) is None          # f[1] lost
    assert rx.rejects == {"counter_skipped": 1}
    assert rx.accept(f[3]) is not None      # re-synchronised on f[2]


def test_a_sync_out_of_sequence_is_rejected_until_resync_frames_in_a_row_agree(rx, catalogue):
    """A jump is followed only after RESYNC_FRAMES SYNCs in a row (a master that restarted at another
    tick, its old sequence stopped); any genuine SYNC of the current sequence between clears it."""
    tx = Transmitter(catalogue["SYNC"])
    assert rx.accept(tx.frame_with_counter(10)) == (10,)
    assert rx.accept(tx.frame_with_counter(11999)) is None        # forged far future
    assert rx.accept(tx.frame_with_counter(3)) is None            # replayed
    assert rx.accept(tx.frame_with_counter(11)) == (11,)          # time goes on from 10
    assert rx.accept(tx.frame_with_counter(14)) is None           # forged two in a row: no longer enough
    assert rx.accept(tx.frame_with_counter(15)) is None
    assert rx.accept(tx.frame_with_counter(12)) == (12,)          # the genuine sequence goes on, clears them
    for t in range(1000, 1000 + RESYNC_FRAMES - 1):             # a restarted master's first SYNCs...
        assert rx.accept(tx.frame_with_counter(t)) is None
    t = 1000 + RESYNC_FRAMES - 1
    assert rx.accept(tx.frame_with_counter(t)) == (t,)            # ...followed on the RESYNC_FRAMES-th
    assert rx.accept(tx.frame_with_counter(t)) is None
    assert rx.rejects == {"tick_out_of_window": 4 + RESYNC_FRAMES - 1, "counter_repeated": 1}


def test_tick_done_frames_follow_the_same_rule(rx, catalogue):
    tx = Transmitter(catalogue["TICK_DONE_OBC"])
    assert rx.accept(tx.frame_with_counter(5)) == (5,)
    assert rx.accept(tx.frame_with_counter(0xFFFFFFF0)) is None
    assert rx.accept(tx.frame_with_counter(6)) == (6,)


def test_out_of_range_field(rx, catalogue):
    spec = catalogue["RW_CMD_X"]
    assert rx.accept(spec.message(2, 1, 12000)) is not None
    assert rx.accept(spec.message(2, 2, 12001)) is None          # SETPOINT beyond [-12000|12000]
    assert rx.accept(spec.message(5, 3, 0)) is None              # MODE 5 undefined
    assert rx.rejects == {"out_of_range": 2}


def test_reasons_are_the_documented_set(rx, catalogue):
    assert set(REASONS) == {"not_classic", "unknown_id", "wrong_length", "bad_crc",
                            "counter_repeated", "counter_skipped", "tick_out_of_window", "out_of_range",
                            "unauthenticated", "stale_freshness", "bad_mac", "backoff",
                            "out_of_step"}                                       # the last five: bus/secoc.py


def _mag_stream(catalogue, n):
    spec = catalogue["MAG_DATA"]
    tx = Transmitter(spec)
    return [tx.frame(k % 1000, 0, 0, 1) for k in range(n)]


def test_a_replayed_old_frame_does_not_move_the_sequence(rx, catalogue):
    """Issue 13: a 1.2 s-old MAG_DATA (12 frames at 10 Hz) replayed into the stream: rejected and
    counted once, and every genuine frame after it accepted (it used to re-synchronise the receiver
    on the stale counter, so the next genuine frame was dropped as a jump too)."""
    f = _mag_stream(catalogue, 60)
    check = rx.checker(catalogue["MAG_DATA"])
    accepted = []
    for k, frame in enumerate(f):
        if k == 30:
            assert check(f[30 - 12]) is None               # the replay
        accepted.append(check(frame) is not None)
    assert all(accepted)
    assert rx.rejects == {"counter_skipped": 1}


def test_a_new_sequence_is_taken_after_two_frames_that_follow_each_other(rx, catalogue):
    """A sender that restarted (its counter from 0 again) is followed after two frames in a row."""
    f = _mag_stream(catalogue, 10)
    restarted = _mag_stream(catalogue, 4)
    for frame in f[:6]:
        assert rx.accept(frame) is not None
    assert rx.accept(restarted[0]) is None                 # a jump: held as a candidate
    assert rx.accept(restarted[1]) is not None             # follows the candidate: re-synchronised
    assert rx.accept(restarted[2]) is not None
    assert rx.rejects == {"counter_skipped": 1}
