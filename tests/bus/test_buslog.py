"""The bulk bus log writes what python-can's CanutilsLogWriter writes, byte for byte, and the
timestamps the recorder's definition gives (SYNC time + worst-case bits since it)."""
from __future__ import annotations

import gzip
import io

import can
from hypothesis import given, settings, strategies as st

from bus.buslog import BusRecorder
from bus.load import FRAME_BITS
from bus.lockstep_bus import LockstepBus
from bus.nodes import SYNC_ID

TICK_S = 0.005


def reference_log(frames: list[can.Message], tick_s: float = TICK_S, bitrate: int = 1_000_000) -> str:
    """The recorder's definition, one frame at a time, through python-can's own writer."""
    out = io.StringIO()
    writer = can.CanutilsLogWriter(out, channel="can0")
    tick_time, bits = 0.0, 0
    for msg in frames:
        if msg.arbitration_id == SYNC_ID and not msg.is_extended_id and len(msg.data) >= 4:
            tick_time, bits = int.from_bytes(msg.data[:4], "little") * tick_s, 0
        bits += FRAME_BITS[min(msg.dlc, 8)]
        writer.on_message_received(can.Message(
            timestamp=round(tick_time + bits / bitrate, 6), arbitration_id=msg.arbitration_id,
            data=msg.data, dlc=msg.dlc, is_extended_id=msg.is_extended_id,
            is_remote_frame=msg.is_remote_frame, is_error_frame=msg.is_error_frame, check=False))
    return out.getvalue()


def record(frames: list[can.Message], path, batch_frames: int) -> BusRecorder:
    tx = LockstepBus(channel="test-buslog")
    rx = LockstepBus(channel="test-buslog")
    rec = BusRecorder(rx, TICK_S, path, batch_frames=batch_frames)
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
    return can.Message(arbitration_id=SYNC_ID, data=tick.to_bytes(4, "little") + b"\x00", is_extended_id=False)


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
@given(st.lists(st.one_of(frame, st.builds(sync, st.integers(0, 2_000_000))), min_size=1, max_size=120),
       st.integers(1, 50))
def test_bulk_log_equals_python_can_writer(tmp_path_factory, frames, batch):
    path = tmp_path_factory.mktemp("log") / "bus.log"
    rec = record(frames, path, batch)
    assert path.read_text() == reference_log(frames)
    assert rec.frames == len(frames)
    assert rec.load.bits == sum(FRAME_BITS[min(m.dlc, 8)] for m in frames)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.one_of(frame, odd, st.builds(sync, st.integers(0, 1000))), min_size=1, max_size=60))
def test_odd_frames_formatted_as_python_can_does(tmp_path_factory, frames):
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


def test_accounting_without_a_log(tmp_path):
    frames = [sync(t) for t in range(50)]
    rec = record(frames, None, 8)
    assert rec.frames == 50 and rec.load.frames[SYNC_ID] == 50
    assert rec.load.bits == 50 * FRAME_BITS[5]
