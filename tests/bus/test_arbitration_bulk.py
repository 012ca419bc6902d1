"""The arbitration model's fast ticks (bus/arbitration.py): figures computed in bulk agree with a
plain per-tick reckoning, and a kept tick holds nothing of what its senders passed as items."""
import gc
import random
import weakref

import numpy as np
import pytest

import bus.arbitration as arbitration
from bus.arbitration import Arbiter
from bus.frame_bits import frame_bits, frame_bits_packed

EXEMPT = frozenset({0x7A0, 0x781})


def reference(ticks: list) -> tuple[int, dict]:
    """Bits and per-id (frames, worst latency in bits) of ticks that all fit: SYNC first, then the
    exempt frames in queue order, then the rest by identifier, ties by queue order."""
    bits, per_id = 0, {}
    for sync, frames in ticks:
        wire = ([(*sync, True)] if sync else []) + [f for f in frames if f[2]] \
            + sorted((f for f in frames if not f[2]), key=lambda f: f[0])        # sorted() is stable
        end = 0
        for fid, data, _ in wire:
            end += frame_bits(fid, bytes(data))
            n, worst = per_id.get(fid & 0x7FF, (0, 0))
            per_id[fid & 0x7FF] = (n + 1, max(worst, end))
        bits += end
    return bits, per_id


@pytest.mark.parametrize("seed", range(6))
def test_bulk_figures_equal_a_per_tick_reckoning(monkeypatch, seed):
    monkeypatch.setattr(arbitration, "BULK_TICKS", [1, 3, 7, 4096][seed % 4])   # several flushes
    rng = random.Random(seed)
    arb = Arbiter(1_000_000, EXEMPT)
    ticks, delivered = [], []
    for t in range(200):
        sync = None
        if rng.random() < 0.9:
            sync = (0x080, bytes(rng.randrange(256) for _ in range(5)))
            arb.open_tick(*sync)
        frames = []
        for k in range(rng.choice([0, 1, 6, 20])):
            fid = rng.choice([0x000, 0x121, 0x331, 0x7A0, 0x781, 0x7FF, rng.randrange(0x800)])
            data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 8)))
            flag = rng.random() < 0.1                        # exempt by flag (a frame not modelled)
            arb.queue(fid, bytearray(data) if k % 2 else data, (t, k), flag)
            frames.append((fid, data, flag or fid in EXEMPT))
        if rng.random() < 0.05:
            arb.summary()                                     # figures asked for within a tick
        delivered.append(arb.end_tick())
        assert delivered[-1] == [(t, k) for k in range(len(frames))]     # all of them, in queue order
        ticks.append((sync, frames))
    s = arb.summary()
    bits, per_id = reference(ticks)
    assert s["bits"] == bits and s["overflow_ticks"] == 0
    assert {k: (v["frames"], v["latency_us_max"]) for k, v in s["per_id"].items()} == \
        {f"0x{i:03X}": (n, float(w)) for i, (n, w) in per_id.items()}       # 1 bit = 1 us at 1 Mbit/s


def test_a_second_sync_in_a_tick_stands_for_the_first():
    arb = Arbiter(1_000_000, EXEMPT)
    arb.open_tick(0x080, b"\x00" * 5)
    arb.open_tick(0x080, b"\xff" * 8)
    arb.queue(0x121, b"\x01", "a")
    assert arb.end_tick() == ["a"]
    s = arb.summary()
    assert s["per_id"]["0x080"]["frames"] == 1
    assert s["bits"] == frame_bits(0x080, b"\xff" * 8) + frame_bits(0x121, b"\x01")


def test_a_kept_tick_holds_no_item():
    class Item:
        pass
    arb = Arbiter(1_000_000, EXEMPT)
    item = Item()
    ref = weakref.ref(item)
    arb.open_tick(0x080, b"\x00" * 5)
    arb.queue(0x121, b"\x01\x02", item)
    assert arb.end_tick() == [item]
    del item
    gc.collect()
    assert ref() is None                                      # delivered: the model let it go
    assert arb.summary()["per_id"]["0x121"]["frames"] == 1    # while its tick's figures were still to come


def test_frame_bits_packed_equals_one_by_one_and_refuses_a_bad_layout():
    rng = np.random.default_rng(3)
    ids = rng.integers(0, 0x800, 500)
    dlcs = rng.integers(0, 9, 500)
    datas = [bytes(rng.integers(0, 256, n).astype(np.uint8)) for n in dlcs]
    packed = np.frombuffer(b"".join(datas), np.uint8)
    one = [frame_bits(int(i), d) for i, d in zip(ids, datas)]
    assert frame_bits_packed(ids, dlcs, packed).tolist() == one
    assert frame_bits_packed([], [], b"").tolist() == []
    with pytest.raises(ValueError, match="DLC"):
        frame_bits_packed([0x100], [9], bytes(9))
    with pytest.raises(ValueError, match="data bytes"):
        frame_bits_packed([0x100, 0x101], [2, 2], bytes(3))
