"""The C nodes of both sides linked with the tick engine into one library (the one place they meet).

``wheel_slice_library()``: bus/c/engine.c, the wheel firmware flightsw/wheel/c/rwc.c unchanged with
its engine node (rwc_node.c) and the codec and contract headers its build generated from bus/adcs.dbc
(flightsw/wheel/c/build.py), and the plant's C twins (plant/c/gyrostat.c, wheel_stand.c), compiled with bus/cbuild.py's
strict flags. Raises bus.cbuild.CBuildError (FirmwareBuildError for the codec) when it cannot build.
"""
from __future__ import annotations

import functools
from pathlib import Path

from bus.cbuild import CBuildError, shared_library
from bus.engine import HEADERS as ENGINE_HEADERS, SOURCES as ENGINE_SOURCES

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "flightsw" / "wheel" / "c"
TWINS = ROOT / "plant" / "c"


@functools.cache
def wheel_slice_library() -> Path:
    """The engine with the wheel firmware's node and the plant's twins, built if needed."""
    from flightsw.wheel.c.build import FirmwareBuildError, library
    try:
        generated = library().parent            # adcs.h, adcs.c, contract.h of this source state
    except FirmwareBuildError as exc:
        raise CBuildError(str(exc)) from None
    return shared_library(
        "wheelslice",
        [*ENGINE_SOURCES, FIRMWARE / "rwc.c", FIRMWARE / "rwc_node.c", generated / "adcs.c", TWINS / "gyrostat.c",
         TWINS / "wheel_stand.c"],
        [*ENGINE_HEADERS, FIRMWARE / "rwc.h", generated / "adcs.h", generated / "contract.h", TWINS / "gyrostat.h",
         TWINS / "wheel_stand.h"])
