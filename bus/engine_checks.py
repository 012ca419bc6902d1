"""The receive checks of one listener in C (bus/c/checks.c), filled from the catalogue.

:class:`RxChecks` is the C twin of a :class:`bus.receiver.Receiver` without SecOC: the same checks
in the same order, the same alive-counter state, the same reasons counted (tests/bus/
test_engine_checks.py runs both over the same streams). The tick engine's C hosts check with it
what their C nodes receive; authenticated frames (bus/secoc.py) are not given to it.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path

from bus.catalogue import Catalogue, FrameSpec
from bus.cbuild import CBuildError, shared_library
from bus.integrity import RESYNC_FRAMES
from bus.receiver import REASONS as RECEIVER_REASONS

C_DIR = Path(__file__).with_name("c")
SOURCES = (C_DIR / "checks.c",)
HEADERS = (C_DIR / "checks.h",)
# chk_check results 1.. (checks.h CHK_*): bus/receiver.py's reasons up to out_of_range, in its order
REASONS = RECEIVER_REASONS[:RECEIVER_REASONS.index("out_of_range") + 1]
MAX_SIGNALS = 16
_u8, _u32, _i64 = ctypes.c_uint8, ctypes.c_uint32, ctypes.c_int64


class Signal(ctypes.Structure):
    """chk_signal_t."""
    _fields_ = [("start", _u8), ("length", _u8), ("is_signed", _u8), ("range", _u8), ("lo", _i64), ("hi", _i64)]


class Spec(ctypes.Structure):
    """chk_spec_t."""
    _fields_ = [("known", _u8), ("length", _u8), ("has_crc", _u8), ("is_tick", _u8), ("n_signals", _u8),
                ("counter_index", _u8), ("modulo", ctypes.c_uint64), ("sig", Signal * MAX_SIGNALS)]


def checks_library() -> Path:
    """The checks alone, built if needed."""
    return shared_library("rxchecks", SOURCES, HEADERS)


@functools.cache
def load(path: str) -> ctypes.CDLL:
    lib = ctypes.CDLL(path)
    lib.chk_size.restype = lib.chk_spec_size.restype = _u32
    lib.chk_init.argtypes = [ctypes.c_void_p, _u32]
    lib.chk_set_spec.argtypes = [ctypes.c_void_p, ctypes.c_uint16, ctypes.POINTER(Spec)]
    lib.chk_check.argtypes = [ctypes.c_void_p, ctypes.c_uint16, ctypes.c_char_p, _u8]
    lib.chk_counts.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    if lib.chk_spec_size() != ctypes.sizeof(Spec):
        raise CBuildError(f"bus/c/checks.h chk_spec_t is {lib.chk_spec_size()} bytes, the wrapper's "
                          f"{ctypes.sizeof(Spec)}")
    return lib


def spec_of(frame: FrameSpec) -> Spec:
    """The C specification of a frame that is not authenticated."""
    if frame.has_mac:
        raise ValueError(f"{frame.name} is authenticated (bus/secoc.py): its checks stay on the Python path")
    if len(frame.signals) > MAX_SIGNALS:
        raise ValueError(f"{frame.name}: {len(frame.signals)} signals, the C checks take at most {MAX_SIGNALS}")
    s = Spec(known=1, length=frame.length, has_crc=int(frame.has_crc),
             is_tick=int(frame.signals[frame.counter_index].name == "TICK"), n_signals=len(frame.signals),
             counter_index=frame.counter_index, modulo=frame.counter_modulo)
    ranged = {i: (lo, hi) for i, lo, hi in frame.range_checks}
    for i, sig in enumerate(frame.signals):
        lo, hi = ranged.get(i, (0, 0))
        s.sig[i] = Signal(sig.start, sig.length, int(sig.signed), int(i in ranged), lo, hi)
    return s


class RxChecks:
    """One listener's checks in C, for every frame of the catalogue that is not authenticated."""

    def __init__(self, catalogue: Catalogue, library: Path | None = None) -> None:
        self.lib = load(str(library or checks_library()))
        self._rx = ctypes.create_string_buffer(self.lib.chk_size())
        self.address = ctypes.addressof(self._rx)
        self.lib.chk_init(self._rx, RESYNC_FRAMES)
        for frame in catalogue.by_id.values():
            if not frame.has_mac:
                if self.lib.chk_set_spec(self._rx, frame.frame_id, ctypes.byref(spec_of(frame))) != 0:
                    raise ValueError(f"{frame.name}: the C checks refused its specification")

    def check(self, frame_id: int, data: bytes) -> str | None:
        """None when accepted, else the reason (counted)."""
        result = self.lib.chk_check(self._rx, frame_id, bytes(data), len(data))
        return None if result == 0 else REASONS[result - 1]

    def _counts(self) -> list[int]:
        out = (_u32 * (len(REASONS) + 1))()
        self.lib.chk_counts(self._rx, out)
        return list(out)

    @property
    def accepted(self) -> int:
        return self._counts()[0]

    @property
    def rejects(self) -> dict[str, int]:
        """Rejects by reason (the non-zero ones), as a Receiver's ``rejects``."""
        return {r: n for r, n in zip(REASONS, self._counts()[1:]) if n}
