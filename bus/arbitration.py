"""The bus as a bus: CAN arbitration and bit time within each 5 ms tick.

Model (used by the in-process bus, bus/lockstep_bus.py, and the hub between processes,
bus/socketcand_hub.py; ``adcs bus stats`` replays a log through it):

- Every node runs its tick's work in zero time on SYNC, so every frame sent in tick k is queued at
  the instant SYNC(k) went out. The bus then carries them back to back, each taking its *actual*
  length (bus/frame_bits.py: its bits, CRC-15 and stuff bits counted) at ``bitrate``; the tick has
  ``budget = bitrate * TICK_S`` bits (bus/contract.py's tick: 5000 at 1 Mbit/s and 5 ms).
- Whenever the bus goes idle the pending frame with the lowest identifier wins arbitration (ISO
  11898-1 section 10.8; ties, which a real bus does not allow, by queue order), as if every node
  had a priority-ordered transmit queue. A frame that ends within the tick is delivered in it;
  the one that starts before the tick's end and ends after it is on the wire across the boundary
  and is delivered in the next tick, whose first bits it takes; the rest wait for the next tick
  and contend again with what is queued there (a newer high-priority frame overtakes them).
  Frames of one identifier keep their order. Each delayed frame is counted per identifier, and
  its latency (from the SYNC it was queued after to the end of its last bit) recorded
  (bus/arbitration_stats.py: ``Arbiter.stats``, ``Arbiter.summary``).
- At most ``backlog_frames`` frames per identifier wait into the next tick (a controller's
  transmit buffers: 3 on bxCAN and MCP2515); newer ones are lost at the sender and counted
  (``dropped``), as a full transmit buffer refuses them.

Time frames are simulation control and are exempt: SYNC stands for every node's own clock as well
as for the CANopen SYNC frame, and time goes on in orbit whatever the bus carries, so SYNC(k) is
never delayed; the TICK_DONE frames are the lockstep handshake, and a delayed one would stop
simulated time, which no bus does. Both are on the wire when this software runs on a real bus
(in real time TICK_DONE is still sent), so their bits are charged first in their tick (after a
frame left on the wire from the tick before), and the arbitrated frames share what is left.
In lockstep the time master must hear TICK_DONE before the tick's end (it ends the tick by
sending the next SYNC), so the buses deliver it to the master at once and to every other
listener in its place among the tick's frames (bus/lockstep_bus.py).

When the tick's frames fit even at their worst-case lengths (``WORST_BITS``) and nothing waits
from before, every frame is delivered and only the statistics need the actual lengths: those
ticks are kept, as identifiers and data in two flat lists (no object per frame: the garbage
collector has nothing to follow, and the senders' messages are not kept alive), and their
lengths and latencies computed in bulk with numpy every ``BULK_TICKS`` ticks
(``frame_bits_packed``); only a tick that may overflow is arbitrated frame by frame.
"""
from __future__ import annotations

import numpy as np

from bus.arbitration_stats import ArbitrationStats
from bus.contract import TICK_S
from bus.frame_bits import WORST_BITS, frame_bits, frame_bits_packed

TX_BACKLOG_FRAMES = 3          # frames per identifier that may wait into the next tick (see above)
BULK_TICKS = 4096              # fast ticks kept before their statistics are computed at once
REALTIME_BULK_TICKS = 32       # in real time: a flush of this many ticks fits in one tick's slack (4096: 10 ms)
BITS_CACHE = 4096              # frames whose actual length is remembered (a babbler repeats one frame)
_SYNC, _EXEMPT, _ARBITRATED = 0, 1, 2     # order of a tick's frames on the wire (bulk statistics)


def tick_done_ids(catalogue) -> frozenset[int]:
    """The lockstep handshake frames of a catalogue: its time frames (alive counter TICK) but SYNC."""
    from bus.nodes import SYNC_ID
    return frozenset(spec.frame_id for spec in catalogue.by_id.values()
                     if spec.signals[spec.counter_index].name == "TICK" and spec.frame_id != SYNC_ID)


class Arbiter:
    """Per tick: ``queue`` every frame sent, then ``end_tick`` returns what was delivered."""

    def __init__(self, bitrate: int, exempt_ids: frozenset[int] = frozenset(),
                 backlog_frames: int = TX_BACKLOG_FRAMES) -> None:
        """``exempt_ids``: frames charged first in their tick and never delayed (the TICK_DONE
        frames); the SYNC that opens a tick is given to ``open_tick``, not queued."""
        if not isinstance(bitrate, int) or bitrate <= 0:
            raise ValueError(f"bitrate {bitrate!r}: expected a positive integer bit/s")
        if not isinstance(backlog_frames, int) or backlog_frames < 0:
            raise ValueError(f"backlog_frames {backlog_frames!r}: expected an integer >= 0")
        self.bitrate = bitrate
        self.bulk_ticks = BULK_TICKS       # REALTIME_BULK_TICKS for a paced run: the same figures, smaller flushes
        self.budget = int(round(bitrate * TICK_S))
        self.exempt = frozenset(exempt_ids)
        self.backlog_frames = backlog_frames
        self.tick = 0                       # ticks ended so far (the open tick's index)
        self._seq = 0                       # queue order of the first frame of the open tick
        # Rows, in two lists (ints and bytes only: nothing for the garbage collector to follow): the
        # kept fast ticks' rows (_flush_bulk), then the open tick's, each tick's SYNC and frames in
        # the order they came; the open tick's items beside them (these three lists are kept).
        self.pending_ids: list[int] = []    # identifiers
        self.pending_datas: list = []       # data
        self.pending_items: list = []       # the open tick's items, one per frame (not for its SYNC)
        self._tick_row = 0                  # the open tick's first row
        self._sync_row = 0                  # the open tick's SYNC row, when it has one
        self._forced: list[int] = []        # rows of frames queued as exempt
        self._b_rows: list[int] = []        # per kept tick: its number of rows
        self._b_sync: list[int] = []        # rows of the kept ticks' SYNCs
        self._worst = 0                     # worst-case bits of the open tick's SYNC (its frames: at end_tick)
        self._sync: tuple | None = None     # (id, data) of the SYNC that opened the tick
        self._carry: list[tuple] = []       # (id, data, item, seq, queued_tick, exempt) waiting from earlier ticks
        self._on_wire: tuple | None = None  # (entry, bits left) crossing into the open tick
        self._bits_of: dict[tuple, int] = {}   # (id, data) -> actual bits, for overflowing ticks
        self._exempt_np = np.array(sorted(self.exempt), np.int64)
        self.stats = ArbitrationStats(bitrate, self.budget)

    # -- per frame ------------------------------------------------------------------------------
    def queue(self, frame_id: int, data: bytes, item, exempt: bool = False) -> None:
        """A frame sent in the open tick (11-bit id, at most 8 bytes); ``item`` comes back from
        ``end_tick`` when it is delivered. ``exempt`` (or an id of ``exempt_ids``): charged first,
        never delayed. For a frame not exempt by flag this is appending ``frame_id``, ``data`` and
        ``item`` to ``pending_ids``, ``pending_datas`` and ``pending_items``, which a caller on
        the hot path may do itself (bus/lockstep_bus.py)."""
        if exempt:
            self._forced.append(len(self.pending_ids))
        self.pending_ids.append(frame_id)
        self.pending_datas.append(data)
        self.pending_items.append(item)

    def open_tick(self, frame_id: int, data: bytes) -> None:
        """The SYNC that opens the tick (exempt, first on the wire)."""
        if self._sync is None:
            self._sync_row = len(self.pending_ids)
            self.pending_ids.append(frame_id)
            self.pending_datas.append(data)
        else:                                        # a second one in the tick stands for the first
            self.pending_ids[self._sync_row] = frame_id
            self.pending_datas[self._sync_row] = data
        self._sync = (frame_id, data)
        self._worst += WORST_BITS[len(data)]

    # -- per tick -------------------------------------------------------------------------------
    def end_tick(self) -> list:
        """Arbitrate the open tick; the items delivered in it, in queue order. Opens the next tick."""
        ids, items = self.pending_ids, self.pending_items
        n = len(items)
        worst = self._worst + n * WORST_BITS[8]
        if worst > self.budget:                     # may not fit at 8 bytes a frame: the exact bound
            worst = self._worst + sum(WORST_BITS[len(self.pending_datas[r])] for r in self._frame_rows())
        if not self._carry and self._on_wire is None and worst <= self.budget:
            if self._sync is not None:
                self._b_sync.append(self._sync_row)
            self._b_rows.append(len(ids) - self._tick_row)
            self._tick_row = len(ids)
            delivered = items[:]
            items.clear()
            if len(self._b_rows) >= self.bulk_ticks:
                self._flush_bulk()
        else:
            delivered = self._arbitrate(self._take_open_tick())
        self._seq += n
        self.tick += 1
        self._worst = 0
        self._sync = None
        return delivered

    def _frame_rows(self) -> list[int]:
        """The open tick's frames' rows, in queue order."""
        sync_row = self._sync_row if self._sync is not None else -1
        return [r for r in range(self._tick_row, len(self.pending_ids)) if r != sync_row]

    def _take_open_tick(self) -> list[tuple]:
        """The open tick's frames as entries (id, data, item, seq, queued_tick, exempt), its rows removed."""
        ids, datas, start = self.pending_ids, self.pending_datas, self._tick_row
        forced = set()
        while self._forced and self._forced[-1] >= start:
            forced.add(self._forced.pop())
        exempt, seq, tick = self.exempt, self._seq, self.tick
        entries = [(ids[r], datas[r], item, seq + k, tick, r in forced or ids[r] in exempt)
                   for k, (r, item) in enumerate(zip(self._frame_rows(), self.pending_items))]
        del ids[start:], datas[start:]
        self.pending_items.clear()
        return entries

    def _bits(self, frame_id: int, data) -> int:
        key = (frame_id, bytes(data))
        bits = self._bits_of.get(key)
        if bits is None:
            if len(self._bits_of) >= BITS_CACHE:
                self._bits_of.clear()
            bits = self._bits_of[key] = frame_bits(frame_id, key[1])
        return bits

    def _arbitrate(self, pending: list[tuple]) -> list:
        budget, stats, tick = self.budget, self.stats, self.tick
        cursor = 0
        done: list[tuple] = []
        if self._on_wire is not None:                 # the frame left on the wire ends first
            entry, left = self._on_wire
            self._on_wire = None
            cursor = left
            stats.bits += left
            stats.record(entry[0], tick - entry[4], cursor)
            done.append(entry)
        if self._sync is not None:
            b = self._bits(*self._sync)
            cursor += b
            stats.bits += b
            stats.record(self._sync[0], 0, cursor)
        contenders = list(self._carry)
        exempt = []
        for e in pending:
            (exempt if e[5] else contenders).append(e)
        for e in exempt:                              # charged first, never delayed
            b = self._bits(e[0], e[1])
            cursor += b
            stats.bits += b
            stats.record(e[0], tick - e[4], cursor)
            done.append(e)
        waiting = []
        contenders.sort(key=lambda e: (e[0], e[3]))
        for k, e in enumerate(contenders):
            b = self._bits(e[0], e[1])
            if cursor + b <= budget:
                cursor += b
                stats.bits += b
                stats.record(e[0], tick - e[4], cursor)
                done.append(e)
                continue
            if cursor < budget:                       # starts now, ends in the next tick
                stats.bits += budget - cursor
                self._on_wire = (e, cursor + b - budget)
                cursor = budget
                waiting = contenders[k + 1:]
            else:
                waiting = contenders[k:]
            break
        if waiting:
            stats.overflow_ticks += 1
            waiting.sort(key=lambda e: e[3])
            kept: list[tuple] = []
            per_id: dict[int, int] = {}
            for e in waiting:
                n = per_id.get(e[0], 0)
                if n < self.backlog_frames:
                    per_id[e[0]] = n + 1
                    kept.append(e)
                else:
                    stats.dropped[e[0] & 0x7FF] += 1
            self._carry = kept
        else:
            self._carry = []
        done.sort(key=lambda e: e[3])
        return [e[2] for e in done]

    def _flush_bulk(self) -> None:
        """Actual bits and latencies of the kept fast ticks, at once."""
        n = self._tick_row
        rows = np.fromiter(self._b_rows, np.int64, len(self._b_rows))
        raw_ids = np.fromiter(self.pending_ids, np.int64, n)
        dlc = np.fromiter(map(len, self.pending_datas), np.int64, n)
        datas = self.pending_datas if len(self.pending_datas) == n else self.pending_datas[:n]
        flat = np.frombuffer(b"".join(datas), np.uint8)
        tick_of = np.repeat(np.arange(len(rows), dtype=np.uint16 if len(rows) <= 0x10000 else np.int64),
                            rows)                                        # each row's kept tick
        kinds = np.where(np.isin(raw_ids, self._exempt_np), _EXEMPT, _ARBITRATED)
        kept_forced = [r for r in self._forced if r < n]
        kinds[np.fromiter(kept_forced, np.int64, len(kept_forced))] = _EXEMPT
        kinds[np.fromiter(self._b_sync, np.int64, len(self._b_sync))] = _SYNC
        # the open tick's rows (when the figures are asked for within a tick) move to the front
        del self.pending_ids[:n], self.pending_datas[:n]
        self._forced = [r - n for r in self._forced if r >= n]
        self._sync_row -= n
        self._tick_row = 0
        self._b_rows.clear()
        self._b_sync.clear()
        if not n:
            return
        ids = raw_ids & 0x7FF
        bits = frame_bits_packed(ids, dlc, flat)
        # on the wire in each tick: SYNC, the exempt frames, then by identifier, ties by queue order
        # (two stable radix sorts of 16-bit keys: by kind and identifier, then by tick)
        order = np.argsort((kinds << 11 | np.where(kinds == _ARBITRATED, ids, 0)).astype(np.uint16), kind="stable")
        order = order[np.argsort(tick_of[order], kind="stable")]
        b, i = bits[order], ids[order]
        cum = np.cumsum(b)                                     # a tick's rows stay where they were:
        rows = rows[rows > 0]
        first = np.cumsum(rows) - rows                         # ...its first row, in either order
        end = cum - np.repeat(cum[first] - b[first], rows)     # bits from its start to each frame's end
        self.stats.record_bulk(i, b, end)

    # -- results --------------------------------------------------------------------------------
    def held(self) -> int:
        """Frames waiting for delivery: the open tick's and those carried from earlier ticks."""
        return len(self.pending_items) + len(self._carry) + (self._on_wire is not None)

    def summary(self) -> dict:
        """Load and per-identifier figures of the ended ticks (JSON-ready: bus/arbitration_stats.py)."""
        self._flush_bulk()
        return self.stats.summary(self.tick, len(self._carry) + (self._on_wire is not None))
