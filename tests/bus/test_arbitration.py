"""The arbitration model: bit time of a frame from the spec, arbitration order, delay and count,
and what a babbling node does to the mission (bus/frame_bits.py, bus/arbitration.py)."""
import numpy as np
import pytest

from bus.arbitration import Arbiter
from bus.contract import TICKS_PER_S
from bus.frame_bits import WORST_BITS, crc15, frame_bits, frame_bits_many


def _stuffed_length(bits: list[int]) -> int:
    """Bits after stuffing (an independent plain loop: a complement after five equal bits)."""
    out, run, last = 0, 0, None
    for b in bits:
        out += 1
        run = run + 1 if b == last else 1
        last = b
        if run == 5:
            out += 1
            last, run = 1 - b, 1
    return out


def test_bit_time_of_a_known_frame_by_hand():
    # id 0x000, DLC 0: SOF, 11 identifier bits, RTR, IDE, r0 and DLC are 19 dominant bits; the
    # CRC-15 of all zeros from a zero register is 0, so the stuffed region is 34 zeros: a stuff
    # bit after each 5 of them, 6 stuff bits. 47 fixed bits (1+11+1+1+1+4+15+1+1+1+7+3) + 6 = 53.
    assert crc15(0x000, b"") == 0
    assert frame_bits(0x000, b"") == 47 + 6
    # id 0x7FF, DLC 0: SOF 0, then eleven 1s (stuff after the 5th and 10th: 2), then RTR IDE r0
    # and DLC 0000: seven 0s after the 1 that ended the id (stuff after the 5th: 1); then the CRC.
    crc = crc15(0x7FF, b"")
    head = [0] + [1] * 11 + [0] * 7
    bits = head + [(crc >> i) & 1 for i in range(14, -1, -1)]
    assert _stuffed_length(head) == 19 + 3
    assert frame_bits(0x7FF, b"") == 13 + _stuffed_length(bits)


def test_crc15_is_the_polynomial_remainder():
    """CRC-15 = remainder of message(x) * x^15 divided by 0xC599 (x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1)."""
    frame_id, data = 0x123, b"\x01\x02"
    bits = [0] + [(frame_id >> i) & 1 for i in range(10, -1, -1)] + [0, 0, 0] + [0, 0, 1, 0] \
        + [(b >> i) & 1 for b in data for i in range(7, -1, -1)]
    value = int("".join(map(str, bits)), 2) << 15
    gen = 0xC599
    while value.bit_length() > 15:
        value ^= gen << (value.bit_length() - 16)
    assert crc15(frame_id, data) == value


def test_actual_length_never_exceeds_the_worst_case_and_bulk_agrees():
    rng = np.random.default_rng(5)
    ids = rng.integers(0, 0x800, 2000)
    dlcs = rng.integers(0, 9, 2000)
    data = rng.integers(0, 256, (2000, 8)).astype(np.uint8)
    data[::3] = 0xFF
    one = np.array([frame_bits(int(i), bytes(d[:n])) for i, n, d in zip(ids, dlcs, data)])
    assert (one <= np.array(WORST_BITS)[dlcs]).all() and (one >= 47 + 8 * dlcs).all()
    assert (frame_bits_many(ids, dlcs, data) == one).all()
    assert WORST_BITS[8] == 135 and WORST_BITS[0] == 55


def test_lowest_id_wins_and_ties_keep_queue_order():
    z8 = b"\x00" * 8
    room = frame_bits(0x050, z8) + 2 * frame_bits(0x100, z8)
    arb = Arbiter(room * TICKS_PER_S)                      # room for exactly the three lowest ids a tick
    us = 1e6 / arb.bitrate                                  # one bit's time
    for fid, tag in ((0x300, "c"), (0x100, "a1"), (0x200, "b"), (0x100, "a2"), (0x050, "z")):
        arb.queue(fid, b"\x00" * 8, tag)
    got = arb.end_tick()
    assert got == ["a1", "a2", "z"]                        # the three lowest ids, delivered in queue order
    assert arb.end_tick() == ["c", "b"]                   # then the rest, next tick
    s = arb.summary()
    assert s["per_id"]["0x200"]["delayed"] == 1 and s["per_id"]["0x300"]["delayed"] == 1
    assert s["per_id"]["0x100"]["delayed"] == 0
    # 0x050 wins first (lowest id): its latency is its own length; 0x100's second frame ends last
    assert s["per_id"]["0x100"]["latency_us_max"] == pytest.approx(room * us, abs=0.1)
    assert s["per_id"]["0x050"]["latency_us_max"] == pytest.approx(frame_bits(0x050, b"\x00" * 8) * us, abs=0.1)


def test_frames_that_do_not_fit_wait_are_counted_and_bounded():
    data = b"\x55" * 8
    bits = frame_bits(0x400, data)
    arb = Arbiter(1_000_000, backlog_frames=2)      # 5000 bits a tick
    per_tick = 5000 // bits                                 # whole frames in a tick
    for k in range(per_tick + 4):
        arb.queue(0x400, data, k)
    first = arb.end_tick()
    assert first == list(range(per_tick))                   # in order, as many as fit
    # one more started before the tick's end and ends in the next; two wait; one was refused
    second = arb.end_tick()
    assert second == [per_tick, per_tick + 1, per_tick + 2]
    s = arb.summary()["per_id"]["0x400"]
    assert s["dropped"] == 1 and s["delayed"] == 3 and s["delay_ticks_max"] == 1
    assert s["latency_us_max"] > 5000                       # waited past its tick


def test_a_delayed_frame_loses_again_to_a_newer_higher_priority_one():
    bits = frame_bits(0x100, b"\x00" * 8)
    arb = Arbiter(2 * bits * TICKS_PER_S)                  # two such frames a tick
    for tag in ("a", "b", "c"):
        arb.queue(0x100, b"\x00" * 8, tag)
    assert arb.end_tick() == ["a", "b"]
    high = next(i for i in range(0x100) if frame_bits(i, b"\x00" * 8) == bits)   # as long, higher priority
    arb.queue(high, b"\x00" * 8, "hi")
    arb.queue(high, b"\x00" * 8, "hi2")
    assert arb.end_tick() == ["hi", "hi2"]                 # "c" waits another tick
    assert arb.end_tick() == ["c"]
    assert arb.summary()["per_id"]["0x100"]["delay_ticks_max"] == 2


def test_exempt_frames_are_never_delayed_and_charged_first():
    data = b"\x00" * 8
    bits = frame_bits(0x000, data)
    arb = Arbiter(1_000_000, exempt_ids=frozenset({0x781}))
    arb.open_tick(0x080, b"\x00" * 5)
    for k in range(60):
        arb.queue(0x000, data, k)
    arb.queue(0x781, b"\x00" * 5, "done")
    got = arb.end_tick()
    assert "done" in got
    room = 5000 - frame_bits(0x080, b"\x00" * 5) - frame_bits(0x781, b"\x00" * 5)
    assert len(got) - 1 == room // bits


def test_fast_ticks_give_the_same_figures_as_arbitrated_ones():
    frames = [(0x300, b"\x12\x34"), (0x121, b"\x01\x02\x03\x04"), (0x7A0, b"\x00" * 5), (0x200, b"\xff" * 8)]
    fast = Arbiter(1_000_000, exempt_ids=frozenset({0x7A0}))
    slow = Arbiter(1_000_000, exempt_ids=frozenset({0x7A0}))
    for arb in (fast, slow):
        for tick in range(3):
            arb.open_tick(0x080, bytes([tick, 0, 0, 0, 0]))
            for fid, d in frames:
                arb.queue(fid, d, fid)
            if arb is slow:
                arb._worst = 10 ** 9                       # force the frame-by-frame path
            assert sorted(arb.end_tick()) == sorted(f for f, _ in frames)
    a, b = fast.summary(), slow.summary()
    assert a["bits"] == b["bits"] and a["per_id"] == b["per_id"]
    assert b["overflow_ticks"] == 0
