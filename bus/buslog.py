"""Bus log in candump format, stamped in simulation time, written in bulk off the 5 ms path.

Each frame's timestamp is the time of the SYNC that opened its tick plus the worst-case bus time
of the frames seen since that SYNC, this one included; only a SYNC that passes the receiver's
checks (length, CRC, the next tick: bus/receiver.py) moves the clock, so a malformed, stale or
forged SYNC is logged where it came but cannot make the log jump (bits / bit rate, ``bus/load.py``). So the
log reads like a capture on a real 1 Mbit/s bus and is the same bit for bit for the same scenario
and seed. The text is python-can's ``CanutilsLogWriter`` format (``candump -L``), byte for byte
(tests/bus/test_buslog.py compares the two); ``can.LogReader``, `adcs bus decode|stats` and
``cantools decode bus/adcs.dbc`` (through ``zcat`` for the compressed log) read it back.

The recorder only keeps references to the frames it drains; every ``BATCH_FRAMES`` frames the
batch is turned into columns, its timestamps and load computed at once, and the text formatted
(``bus/candump.py``) and written by a worker thread. A path ending in ``.gz`` is written as
gzip, one complete member per batch (so a killed run leaves every finished batch readable;
python-can and zcat read concatenated members), compressed at level 1 in the worker, where zlib
runs without the interpreter lock.
"""
from __future__ import annotations

import zlib
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from operator import attrgetter
from pathlib import Path

import can
import numpy as np

from bus import candump
from bus.catalogue import default_catalogue
from bus.contract import TICK_S
from bus.load import FRAME_BITS, NOMINAL_BITRATE, BusLoad
from bus.nodes import SYNC_ID
from bus.receiver import Receiver

BATCH_FRAMES = 16384           # frames per formatted batch (about 12 s of the mission)
REALTIME_BATCH_FRAMES = 256    # in real time: a batch costs about 0.2 ms, inside one tick's slack
                               # (16,384 frames took 10-20 ms: an overrun every 12 s, measured)
MAX_BATCHES_IN_FLIGHT = 4      # batches queued for the writer before the recorder waits
GZIP_LEVEL = 1                 # 4.3x smaller than the text, 140 MB/s here (level 6: 5.2x, 34 MB/s)
LOG_FILES = {"gz": "bus.log.gz", "text": "bus.log", "none": None}   # --bus-log choices -> file name
_COLUMNS = attrgetter("arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame",
                      "dlc", "data")
_BITS = np.array(FRAME_BITS, np.int64)
_CAN_ERR_FLAG_BUSERROR = 0x20000000 | 0x00000080     # what python-can writes for an error frame


def log_path(out: Path, kind: str) -> Path | None:
    """The bus log file of a run folder for ``--bus-log kind`` (gz, text or none)."""
    if kind not in LOG_FILES:
        raise ValueError(f"--bus-log {kind!r}: expected one of {', '.join(LOG_FILES)}")
    name = LOG_FILES[kind]
    return None if name is None else Path(out) / name


def slow_line(timestamp: float, channel: str, frame_id: int, extended: bool, remote: bool,
              error: bool, data: bytes) -> str:
    """One line as python-can's CanutilsLogWriter writes it, for the frames ``candump.lines``
    does not cover (extended, remote, error frames, odd DLC or id)."""
    if error:
        head = f"({timestamp:f}) {channel} {_CAN_ERR_FLAG_BUSERROR:08X}#"
    else:
        head = f"({timestamp:f}) {channel} {frame_id:08X}#" if extended else f"({timestamp:f}) {channel} {frame_id:03X}#"
    eol = "\n" if error else " R\n"
    return f"{head}R{eol}" if remote else f"{head}{bytes(data).hex().upper()}{eol}"


class _Sink:
    """Writes formatted batches to a file in order, from one worker thread (gzip by suffix)."""

    def __init__(self, path: Path | str, channel: str) -> None:
        self.path = Path(path)
        self.channel = channel
        self.gzip = self.path.suffix == ".gz"
        self._file = open(self.path, "wb")
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="buslog")
        self._queued: deque[Future] = deque()

    def submit(self, columns: tuple | None, text: bytes | None) -> None:
        """Queue a batch: vectorised ``columns`` for candump.lines, or ``text`` already formatted."""
        self._queued.append(self._pool.submit(self._write, columns, text))
        while len(self._queued) > MAX_BATCHES_IN_FLIGHT:
            self._queued.popleft().result()          # back-pressure; raises a writer error (disk full)

    def _write(self, columns: tuple | None, text: bytes | None) -> None:
        out = candump.lines(*columns, channel=self.channel) if columns is not None else text
        if self.gzip:
            z = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, 31)     # wbits 31: a gzip member, mtime 0
            out = z.compress(out) + z.flush()
        self._file.write(out)
        self._file.flush()

    def close(self) -> None:
        try:
            while self._queued:
                self._queued.popleft().result()
        finally:
            self._pool.shutdown(wait=True)
            self._file.close()


class BusRecorder:
    """Listens on its own bus connection; logs and accounts every frame it sees."""

    def __init__(self, bus: can.BusABC, path: Path | str | None = None,
                 channel: str = "can0", bitrate: int = NOMINAL_BITRATE,
                 batch_frames: int = BATCH_FRAMES) -> None:
        """``path``: candump text, gzip-compressed if it ends in ``.gz``; None: account only."""
        self.bus = bus
        self.channel = channel
        self.load = BusLoad(bitrate)
        self.frames = 0
        self._bit_s = 1.0 / bitrate
        self.batch_frames = batch_frames      # set to REALTIME_BATCH_FRAMES for a paced run
        self._pending: list[can.Message] = []
        self._tick_time = 0.0          # time of the last SYNC seen, s
        self._bits_in_tick = 0         # worst-case bits since it
        self._first_us: int | None = None
        cat = default_catalogue()
        self._sync_check = Receiver(cat).checker(cat.by_id[SYNC_ID])      # which SYNCs move the clock
        self._sink = _Sink(path, channel) if path is not None else None

    def poll(self) -> int:
        """Take every frame waiting on the bus; returns how many."""
        drain = getattr(self.bus, "drain", None)
        if drain is not None and self.bus._filters is None:       # the lockstep bus: take all at once
            frames = drain()
        else:
            frames = []
            recv = self.bus.recv
            while (msg := recv(0)) is not None:
                frames.append(msg)
        self.add(frames)
        return len(frames)

    def add(self, frames: list) -> None:
        """Frames in bus order: those :meth:`poll` took, or ones the recorder did not receive on its bus
        (the tick engine's rows)."""
        self._pending += frames
        self.frames += len(frames)
        if len(self._pending) >= self.batch_frames:
            self._process()

    def _process(self) -> None:
        batch, self._pending = self._pending, []
        n = len(batch)
        if n == 0:
            return
        ids_l, ext_l, rtr_l, err_l, dlc_l, datas = zip(*map(_COLUMNS, batch))
        ids = np.array(ids_l, np.int64)
        ext = np.array(ext_l, bool)
        dlc = np.array(dlc_l, np.int64)
        lens = np.fromiter(map(len, datas), np.int64, n)
        dlc8 = np.minimum(dlc, 8)
        bits = _BITS[dlc8]
        self.load.add_many(ids, dlc8, bits)
        if self._sink is None:
            return
        # payload bytes, padded to 8 per frame
        data = np.zeros((n, 8), np.uint8)
        take = np.minimum(lens, 8)
        flat = np.frombuffer(b"".join(bytes(d[:8]) for d in datas) if (lens > 8).any()
                             else b"".join(datas), np.uint8)
        rows = np.repeat(np.arange(n), take)
        starts = np.cumsum(take) - take
        data[rows, np.arange(len(flat)) - np.repeat(starts, take)] = flat
        # timestamps: the last SYNC's time plus the bits since it, carried across batches
        is_sync = np.zeros(n, bool)                  # the SYNCs that pass every check move the clock
        for i in np.flatnonzero(ids == SYNC_ID).tolist():
            is_sync[i] = self._sync_check(batch[i]) is not None
        last = np.maximum.accumulate(np.where(is_sync, np.arange(n), -1))
        cum = np.cumsum(bits)
        sync_tick = data[:, :4].copy().view("<u4").ravel().astype(np.int64)
        seg = last >= 0
        ls = np.where(seg, last, 0)
        bits_in_tick = np.where(seg, cum - cum[ls] + bits[ls], self._bits_in_tick + cum)
        tick_time = np.where(seg, sync_tick[ls] * TICK_S, self._tick_time)
        t_us = np.rint((tick_time + bits_in_tick * self._bit_s) * 1e6).astype(np.int64)
        self._tick_time = float(tick_time[-1])
        self._bits_in_tick = int(bits_in_tick[-1])
        if self._first_us is None:
            self._first_us = int(t_us[0])
        np.maximum(t_us, self._first_us, out=t_us)   # CanutilsLogWriter: never before the first frame
        odd = ext | np.array(rtr_l, bool) | np.array(err_l, bool) | (dlc != lens) | (ids < 0) | (ids > 0x7FF)
        if not odd.any():
            self._sink.submit((t_us, ids, dlc, data), None)
            return
        text = "".join(slow_line(t / 1e6, self.channel, m.arbitration_id, m.is_extended_id,
                                 m.is_remote_frame, m.is_error_frame, m.data)
                       for t, m in zip(t_us.tolist(), batch))
        self._sink.submit(None, text.encode("ascii"))

    def close(self) -> None:
        """Format what is pending, wait for the writer, close the file (twice is harmless)."""
        try:
            self._process()
        finally:
            if self._sink is not None:
                sink, self._sink = self._sink, None
                sink.close()
