"""The tick engine (bus/c/engine.c) through ctypes: frame rows, routing, the schedule, time frames.

:class:`TickEngine` wraps one engine in a library that a composition built with its C nodes linked
in (tools/composition/engine_build.py). C nodes are added by the addresses of their receive and
step functions and their state; Python nodes by slot, period and phase. :meth:`TickEngine.run`
runs until a tick limit or until a Python node is due or has frames (``PYTHON``: then :meth:`rows`
gives what was sent, :meth:`push` takes what the Python nodes send, and ``run`` goes on). The
delivery model and the row order are engine.h's.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from bus.cbuild import CBuildError, exported_layout

C_DIR = Path(__file__).with_name("c")
SOURCES = (C_DIR / "engine.c", C_DIR / "checks.c")
HEADERS = (C_DIR / "engine.h", C_DIR / "checks.h")
DONE, PYTHON, RING_FULL = 0, 1, 2
ROWS_PER_READ = 4096

_u8, _u16, _u32, _vp = ctypes.c_uint8, ctypes.c_uint16, ctypes.c_uint32, ctypes.c_void_p


class Row(ctypes.Structure):
    """eng_row_t."""
    _fields_ = [("tick", _u32), ("slot", _u16), ("seq", _u16), ("id", _u16), ("len", _u8), ("data", _u8 * 8)]


class FrameC(ctypes.Structure):
    """eng_frame_t."""
    _fields_ = [("id", _u16), ("len", _u8), ("data", _u8 * 8)]


@functools.cache
def load(path: str) -> ctypes.CDLL:
    """A library holding the engine, argument types declared and layout checked."""
    lib = ctypes.CDLL(path)
    lib.eng_new.argtypes, lib.eng_new.restype = [_u16], _vp
    lib.eng_free.argtypes, lib.eng_free.restype = [_vp], None
    lib.eng_add_node.argtypes = [_vp, _u16, _u32, _u32, _vp, _vp, _vp]
    lib.eng_add_python.argtypes = [_vp, _u16, _u32, _u32]
    lib.eng_add_tick_frame.argtypes = [_vp, _u16, _u16]
    lib.eng_subscribe.argtypes = [_vp, ctypes.c_int, _u16]
    lib.eng_set_checks.argtypes = [_vp, ctypes.c_int, _vp]
    lib.eng_run.argtypes = [_vp, _u32]
    lib.eng_tick.argtypes, lib.eng_tick.restype = [_vp], _u32
    lib.eng_due.argtypes = [_vp, ctypes.c_int]
    lib.eng_push.argtypes = [_vp, _u16, _u16, ctypes.c_char_p, _u8]
    lib.eng_rows.argtypes, lib.eng_rows.restype = [_vp, _vp, _u32], _u32
    layout = exported_layout(lib, "eng_layout")
    if layout != [ctypes.sizeof(FrameC), ctypes.sizeof(Row)]:
        raise CBuildError(f"bus/c/engine.h layout {layout} differs from the wrapper's "
                          f"{[ctypes.sizeof(FrameC), ctypes.sizeof(Row)]}")
    return lib


class TickEngine:
    """One engine; every method is one call into C."""

    def __init__(self, library: Path, sync_id: int) -> None:
        self.lib = load(str(library))
        self._e = self.lib.eng_new(sync_id)
        if not self._e:
            raise MemoryError("the tick engine could not be allocated")
        self._rows = (Row * ROWS_PER_READ)()

    def _checked(self, result: int, what: str) -> int:
        if result < 0:
            raise ValueError(f"tick engine: {what} refused ({'full' if result == -1 else 'bad argument'})")
        return result

    def add_c_node(self, slot: int, period: int, phase: int, receive: int | None, step: int | None,
                   ctx: int) -> int:
        """A C node by the addresses of its receive and step functions and of its state."""
        return self._checked(self.lib.eng_add_node(self._e, slot, period, phase, receive, step, ctx), "add_c_node")

    def add_python(self, slot: int, period: int = 1, phase: int = 0) -> int:
        return self._checked(self.lib.eng_add_python(self._e, slot, period, phase), "add_python")

    def add_tick_frame(self, slot: int, frame_id: int) -> int:
        return self._checked(self.lib.eng_add_tick_frame(self._e, slot, frame_id), "add_tick_frame")

    def set_checks(self, node: int, checks_address: int) -> None:
        """C node ``node`` receives what its host's checks (bus/engine_checks.py RxChecks) accept."""
        self._checked(self.lib.eng_set_checks(self._e, node, checks_address), "set_checks")

    def subscribe(self, node: int, frame_id: int) -> None:
        self._checked(self.lib.eng_subscribe(self._e, node, frame_id), "subscribe")

    def run(self, until: int) -> int:
        """DONE (tick ``until`` reached), PYTHON (Python has work in :attr:`tick`) or RING_FULL."""
        return self._checked(self.lib.eng_run(self._e, until), "run (a tick carried too many frames)")

    @property
    def tick(self) -> int:
        return self.lib.eng_tick(self._e)

    def due(self, node: int) -> bool:
        return bool(self.lib.eng_due(self._e, node))

    def push(self, slot: int, frame_id: int, data: bytes) -> None:
        """A frame a Python node sent in the open tick."""
        self._checked(self.lib.eng_push(self._e, slot, frame_id, bytes(data), len(data)), "push")

    def rows(self) -> list[tuple[int, int, int, int, bytes]]:
        """Rows not read yet, oldest first: (tick, slot, seq, id, data)."""
        out, buf = [], self._rows
        while n := self.lib.eng_rows(self._e, buf, ROWS_PER_READ):
            out += [(r.tick, r.slot, r.seq, r.id, bytes(r.data[:r.len])) for r in buf[:n]]
        return out

    def close(self) -> None:
        if self._e:
            self.lib.eng_free(self._e)
            self._e = None

    def __del__(self) -> None:
        self.close()


MAX_SIGNALS = 16


class Codec(ctypes.Structure):
    """eng_codec_t: a frame layout from the DBC."""
    _fields_ = [("id", _u16), ("length", _u8), ("has_crc", _u8), ("n_signals", _u8), ("counter_index", _u8),
                ("start", _u8 * MAX_SIGNALS), ("bits", _u8 * MAX_SIGNALS)]


def codec_of(spec) -> Codec:
    """The C layout of a catalogue frame (bus/catalogue.py FrameSpec) that is not authenticated."""
    if spec.has_mac or len(spec.signals) > MAX_SIGNALS:
        raise ValueError(f"{spec.name}: the C codec takes frames without a MAC of at most {MAX_SIGNALS} signals")
    c = Codec(id=spec.frame_id, length=spec.length, has_crc=int(spec.has_crc), n_signals=len(spec.signals),
              counter_index=spec.counter_index)
    for i, s in enumerate(spec.signals):
        c.start[i], c.bits[i] = s.start, s.length
    return c
