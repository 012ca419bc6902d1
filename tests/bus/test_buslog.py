"""The bulk bus log writes what python-can's CanutilsLogWriter writes, byte for byte, and the
timestamps the recorder's definition gives (time of the last valid SYNC + worst-case bits since it;
a malformed, stale or forged SYNC does not move the clock)."""
from __future__ import annotations

import gzip
import io

import can
from hypothesis import given, settings, strategies as st

from bus.buslog import BusRecorder
from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from bus.integrity import RESYNC_FRAMES
from bus.load import FRAME_BITS
from bus.lockstep_bus import LockstepBus
from bus.nodes import SYNC_ID

SYNC = default_catalogue()["SYNC"]


def moves_clock(msg: can.Message, state: dict) -> bool:
    """The oracle of a clock-setting SYNC: intact (length, CRC), and the next tick, or the last of
    RESYNC_FRAMES out-of-sequence ones that follow each other (bus/integrity.py)."""
    if msg.arbitration_id != SYNC_ID or msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
        return False
    fields = SYNC.decode(bytes(msg.data))
    if not isinstance(fields, tuple) or msg.dlc != SYNC.length:
        return False
    tick, last, pending = fields[0], state.get("last"), state.get("pending")
    if last is not None and tick != (last + 1) % 2 ** 32:
        if tick == last:
            return False
        run = pending[1] + 1 if pending is not None and tick == (pending[0] + 1) % 2 ** 32 else 1
        if run < RESYNC_FRAMES:
            state["pending"] = (tick, run)
            return False
    state["last"], state["pending"] = tick, None
    return True


def reference_log(frames: list[can.Message], bitrate: int = 1_000_000) -> str:
    """The recorder's definition, one frame at a time, through python-can's own writer."""
    out = io.StringIO()
    writer = can.CanutilsLogWriter(out, channel="can0")
    tick_time, bits, state = 0.0, 0, {}
    for msg in frames:
        if moves_clock(msg, state):
            tick_time, bits = int.from_bytes(msg.data[:4], "little") * TICK_S, 0
        bits += FRAME_BITS[min(msg.dlc, 8)]
        writer.on_message_received(can.Message(
            timestamp=round(tick_time + bits / bitrate, 6), arbitration_id=msg.arbitration_id,
            data=msg.data, dlc=msg.dlc, is_extended_id=msg.is_extended_id,
            is_remote_frame=msg.is_remote_frame, is_error_frame=msg.is_error_frame, check=False))
    return out.getvalue()


def record(frames: list[can.Message], path, batch_frames: int) -> BusRecorder:
    tx = LockstepBus(channel="test-buslog")
    rx = LockstepBus(channel="test-buslog")
    rec = BusRecorder(rx, path, batch_frames=batch_frames)
    try:
        for i, msg in enumerate(frames):
            tx.send(msg)
            if i % 7 == 0:
                rec.poll()
        rec.poll()
    finally:
        rec.close()
        tx.shutdown()
        rx.shutdown()
    return rec


def sync(tick: int) -> can.Message:
    return SYNC.message(tick)


def with_next_syncs(items: list) -> list[can.Message]:
    """Frames, with each None turned into the SYNC of the next tick (the usual case)."""
    out, tick = [], 0
    for item in items:
        if item is None:
            tick += 1
            item = sync(tick)
        out.append(item)
    return out


bad_sync = st.one_of(                                   # wrong length, bad CRC
    st.builds(lambda t: can.Message(arbitration_id=SYNC_ID, data=t.to_bytes(4, "little"), is_extended_id=False),
              st.integers(0, 2 ** 32 - 1)),
    st.builds(lambda t: can.Message(arbitration_id=SYNC_ID, data=t.to_bytes(4, "little") + b"\x00",
                                    is_extended_id=False), st.integers(0, 2 ** 32 - 1)))


frame = st.builds(
    lambda i, data: can.Message(arbitration_id=i, data=data, is_extended_id=False),
    st.integers(0, 0x7FF), st.binary(min_size=0, max_size=8))
odd = st.one_of(
    st.builds(lambda i, d: can.Message(arbitration_id=i, data=d, is_extended_id=True),
              st.integers(0, 0x1FFFFFFF), st.binary(max_size=8)),
    st.builds(lambda i: can.Message(arbitration_id=i, is_remote_frame=True, dlc=2, is_extended_id=False),
              st.integers(0, 0x7FF)),
    st.builds(lambda: can.Message(is_error_frame=True, data=b"\x01\x02")),
    st.builds(lambda i: can.Message(arbitration_id=i, data=b"\x01", is_extended_id=False, check=False),
              st.integers(0x800, 0xFFF)))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(frame, st.none(), st.none(), st.builds(sync, st.integers(0, 2_000_000)), bad_sync),
                min_size=1, max_size=120), st.integers(1, 50))
def test_bulk_log_equals_python_can_writer(tmp_path_factory, items, batch):
    frames = with_next_syncs(items)
    path = tmp_path_factory.mktemp("log") / "bus.log"
    rec = record(frames, path, batch)
    assert path.read_text() == reference_log(frames)
    assert rec.frames == len(frames)
    assert rec.load.bits == sum(FRAME_BITS[min(m.dlc, 8)] for m in frames)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.one_of(frame, odd, st.none(), st.builds(sync, st.integers(0, 1000))), min_size=1, max_size=60))
def test_odd_frames_formatted_as_python_can_does(tmp_path_factory, items):
    frames = with_next_syncs(items)
    path = tmp_path_factory.mktemp("log") / "bus.log"
    record(frames, path, 16)
    assert path.read_text() == reference_log(frames)


def test_gzip_log_is_the_text_log_compressed_and_readable(tmp_path):
    frames = [sync(t) if k == 0 else can.Message(arbitration_id=0x121 + k, data=bytes([t % 256, k]),
                                                   is_extended_id=False)
              for t in range(300) for k in range(4)]
    record(frames, tmp_path / "bus.log", 100)
    record(frames, tmp_path / "bus.log.gz", 100)
    assert gzip.decompress((tmp_path / "bus.log.gz").read_bytes()) == (tmp_path / "bus.log").read_bytes()
    assert [m.arbitration_id for m in can.LogReader(str(tmp_path / "bus.log.gz"))] == \
        [m.arbitration_id for m in frames]


def test_a_bad_or_forged_sync_does_not_move_the_clock(tmp_path):
    enc = [can.Message(arbitration_id=0x121, data=b"\x00\x10\x01\x8f", is_extended_id=False)]
    frames = [sync(0), *enc, sync(1), *enc,
              can.Message(arbitration_id=SYNC_ID, data=(67305985).to_bytes(4, "little"), is_extended_id=False),
              *enc, sync(11999), *enc, sync(2), *enc]
    record(frames, tmp_path / "bus.log", 4)
    stamps = [float(line.split(")")[0][1:]) for line in (tmp_path / "bus.log").read_text().splitlines()]
    assert stamps == sorted(stamps) and stamps[-1] < 0.011          # ticks 0, 1, 2 only: no jump

def test_accounting_without_a_log(tmp_path):
    frames = [sync(t) for t in range(50)]
    rec = record(frames, None, 8)
    assert rec.frames == 50 and rec.load.frames[SYNC_ID] == 50
    assert rec.load.bits == 50 * FRAME_BITS[5]
