"""bus/c/checks.c against bus/receiver.py: the same verdict for every frame of long streams of every
catalogue frame that is not authenticated (in sequence, repeated, lost, replayed, restarted senders,
corrupt CRCs, wrong lengths, fields out of range, unknown ids), the same rejects by reason, the same
frames accepted."""
from __future__ import annotations

import random

import pytest
from hypothesis import given, settings, strategies as st

from bus.catalogue import default_catalogue
from bus.cbuild import CBuildError
from bus.engine_checks import RxChecks, checks_library, spec_of
from bus.frame import Frame
from bus.receiver import Receiver

try:
    checks_library()
    REASON = None
except CBuildError as exc:
    REASON = str(exc).splitlines()[0]
pytestmark = pytest.mark.skipif(REASON is not None, reason=str(REASON))
CAT = default_catalogue()
PLAIN = [s for s in CAT.by_id.values() if not s.has_mac]


def _stream(rng: random.Random, n: int) -> list[tuple[int, bytes]]:
    """Frames of a few ids with their counters moving as senders, links and attackers move them."""
    specs = rng.sample(PLAIN, 4)
    counters = {s.frame_id: rng.randrange(s.counter_modulo) for s in specs}
    out, sent = [], []
    for _ in range(n):
        s = rng.choice(specs)
        fid = s.frame_id
        kind = rng.random()
        if kind < 0.08 and sent:
            out.append(rng.choice(sent))                          # a replay of an older frame
            continue
        step = 1 if kind < 0.7 else rng.choice((0, 2, 3, rng.randrange(s.counter_modulo)))
        counters[fid] = (counters[fid] + step) % s.counter_modulo
        fields = []
        for i, sig in enumerate(s.signals):
            if i == s.counter_index:
                fields.append(counters[fid])
            elif rng.random() < 0.05:                              # anywhere in the field: out of range too
                fields.append(rng.randrange(-(1 << (sig.length - 1)), 1 << (sig.length - 1)) if sig.signed
                              else rng.randrange(1 << sig.length))
            else:
                fields.append(rng.randint(sig.raw_min, sig.raw_max))
        data = bytearray(s.pack(*fields))
        r = rng.random()
        if r < 0.04:
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)   # a bit flip: the CRC catches it
        elif r < 0.06:
            data = data[:-1] if len(data) > 1 else data + b"\x00"     # a wrong length
        elif r < 0.07:
            fid = 0x7FE                                                # an id the catalogue does not know
        out.append((fid, bytes(data)))
        sent.append((fid, bytes(data)))
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_c_checks_give_the_receivers_verdicts(seed):
    rng = random.Random(seed)
    py, c = Receiver(CAT), RxChecks(CAT)
    for fid, data in _stream(rng, 400):
        spec = CAT.by_id.get(fid)
        fields = py.accept(Frame(fid, data), spec)
        reason = c.check(fid, data)
        assert (fields is None) == (reason is not None), (hex(fid), data.hex(), reason)
    assert c.rejects == {k: v for k, v in py.rejects.items() if v}
    assert c.accepted == py.accepted


def test_every_check_is_exercised_and_an_authenticated_frame_stays_python():
    rng = random.Random(7)
    c = RxChecks(CAT)
    for fid, data in _stream(rng, 20_000):
        c.check(fid, data)
    assert set(c.rejects) >= {"unknown_id", "wrong_length", "bad_crc", "counter_repeated", "out_of_range"}
    assert set(c.rejects) & {"counter_skipped", "tick_out_of_window"}
    secured = next(s for s in CAT.by_id.values() if s.has_mac)
    with pytest.raises(ValueError, match="authenticated"):
        spec_of(secured)
