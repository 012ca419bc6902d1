"""Which engine carries a run's 5 ms path: ``[engine] kind`` resolved against what builds here.

``"python"`` is the reference path. ``"c"`` runs the compiled twins of the hot nodes: today the
plant's gyrostat integrator (plant/c/gyrostat.c: the same bits, docs/tick-engine.md). The default
``""`` is ``"c"`` where the C twins build and ``"python"`` otherwise, with a one-line note on
stderr; an explicit ``"c"`` that cannot build is bad input (ValueError naming why).
:func:`engine_kind` writes the resolved kind back into the scenario, so summary.json names the
engine that ran.
"""
from __future__ import annotations

import sys

from tools.scenario import Scenario


def engine_kind(scn: Scenario) -> str:
    """``scn["engine"]["kind"]`` resolved to "python" or "c" (and stored there)."""
    engine = scn["engine"]
    kind = engine["kind"]
    if kind in ("", "c"):
        from plant import c as twins
        reason = twins.available()
        if reason and kind == "c":
            raise ValueError(f'{scn.path.name} [engine] kind = "c": the C twins do not build here ({reason}); '
                             'use kind = "python"')
        if reason:
            print(f"note: the C engine does not build here ({reason}): the pure-Python path runs", file=sys.stderr)
        kind = "python" if reason else "c"
    engine["kind"] = kind
    return kind
