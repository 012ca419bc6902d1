"""Which engine carries a run's 5 ms path: ``[engine] kind`` resolved against what builds here.

``"python"`` is the reference path. ``"c"`` runs the 5 ms path on the tick engine with the C nodes
of both sides (docs/tick-engine.md: the same bits) and the plant's gyrostat twin. The default
``""`` is ``"c"`` where the C engine builds and ``"python"`` otherwise, with a one-line note on
stderr; an explicit ``"c"`` that cannot build is bad input (ValueError naming why).
:func:`engine_kind` writes the resolved kind back into the scenario. A run whose boundaries need
python-can (real time, another interface, SecOC, faults) takes python-can whatever the kind
(:func:`on_engine`; mission_engine.py adds the mission's own conditions).
"""
from __future__ import annotations

import sys

from tools.scenario import Scenario

ENGINE_FIRMWARES = ("python", "c")   # the wheel firmwares the engine carries (a board, qemu or slcan, is python-can's)


def _unavailable() -> str | None:
    """None when the plant's twins and the engine's library build here, else the one-line reason."""
    from bus.cbuild import CBuildError
    from plant import c as twins
    from tools.composition.engine_build import wheel_slice_library
    reason = twins.available()
    if reason is None:
        try:
            wheel_slice_library()
        except CBuildError as exc:
            reason = str(exc).splitlines()[0]
    return reason


def engine_kind(scn: Scenario) -> str:
    """``scn["engine"]["kind"]`` resolved to "python" or "c" (and stored there)."""
    engine = scn["engine"]
    kind = engine["kind"]
    if kind in ("", "c"):
        reason = _unavailable()
        if reason and kind == "c":
            raise ValueError(f'{scn.path.name} [engine] kind = "c": the C engine does not build here ({reason}); '
                             'use kind = "python"')
        if reason:
            print(f"note: the C engine does not build here ({reason}): the pure-Python path runs", file=sys.stderr)
        kind = "python" if reason else "c"
    engine["kind"] = kind
    return kind


def on_engine(scn: Scenario, interface: str | None, realtime: bool = False) -> bool:
    """Whether a run's 5 ms path goes on the tick engine: kind c, lockstep on the in-process
    ``lockstep`` interface with the arbitration model, a firmware the engine carries and no SecOC
    (else python-can: wheel_system.py, plant_system.py)."""
    return (engine_kind(scn) == "c" and not realtime and scn["wheel"]["firmware"] in ENGINE_FIRMWARES and scn.secoc is None
            and (interface or scn["bus"]["interface"]) == "lockstep" and scn["bus"]["arbitration"])
