"""One campaign run, as a worker executes it: a pure function of its spec (no state of the machine).

The spec is plain data (picklable, JSON-able): the base scenario, its overrides (seed and dispersed
values), the flight's nominal model, whether the metrics include the orbit-knowledge ones
(``orbit_metrics``), where to keep the artefacts (None: a temporary folder, removed: only the summary
and the metrics come back).
"""
from __future__ import annotations

import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

from tools.campaigns import metrics


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """{"run", "seed", "status" ("ok" / "failed"), "error", "metrics", "summary", "wall_s"}; never raises
    for a failing run (the failure is the result)."""
    from tools.composition import mission_run
    from tools import scenario
    t0 = time.monotonic()
    result: dict[str, Any] = {"run": spec["run"], "seed": spec["seed"], "status": "ok", "error": "",
                              "metrics": {}, "summary": None}
    try:
        scn = scenario.load(spec["scenario"], spec["overrides"])
        scn.flight_model.update(spec.get("flight_model", {}))
        keep = spec.get("keep_dir")
        if keep:
            out = Path(keep) / f"run-{spec['run']:05d}"
            out.mkdir(parents=True, exist_ok=True)
            summary = mission_run.run(scn, out, None, None, None, bus_log=spec.get("bus_log", "none"))
        else:
            with tempfile.TemporaryDirectory(prefix="adcs-mc-") as tmp:
                summary = mission_run.run(scn, Path(tmp), None, None, None, bus_log="none", plots_too=False)
        summary.pop("rate_groups", None)
        result["metrics"] = metrics.flatten(summary, scn.windows, spec.get("orbit_metrics", False))
        result["summary"] = summary
    except Exception as exc:            # the run failed: say how, in one line, and keep the campaign going
        where = traceback.extract_tb(exc.__traceback__)[-1]
        result.update(status="failed", error=f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})")
    result["wall_s"] = round(time.monotonic() - t0, 3)
    return result
