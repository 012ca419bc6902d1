"""`adcs seeds`: the mission over a list of seeds (no dispersion), one table of the pointing figures.

What the pointing requirement is signed off on before a Monte Carlo campaign: the nominal mission,
every disturbance on, seeds 1-10 by default (each seed draws the sensor noise and the initial
tumble). ``--set SECTION.KEY=VALUE`` changes a scenario parameter for every run (an ablation:
``--set adcs.CTRL_FAST=0``, ``--set star_tracker.roll_sigma_deg=0.1``, ``--set window.1.approach_s=120``
for the first [[window]]). Runs on the campaign
engine (Dask, tools/campaigns/engine.py). Writes into OUT: seeds.csv (one row per seed, every
metric of tools/campaigns/metrics.py), summaries.jsonl and seeds.md (the per-seed table of the
window figures, with the median and the worst over the seeds, and the requirement limits).
Exit 0 when every run ran, 1 when one failed.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from tools.commands.cli import finite_positive
from tools.commands.montecarlo_cmd import add_engine_args, run_list
from tools.commands.parsers import command_parser

PROG = "adcs seeds"
# the figures of the table, per window: (metric suffix, column title, requirement limit or None)
TABLE = (("pointing_error_arcsec_p95", "pointing p95 [arcsec]", 70.0),
         ("stability_arcsec_s_p95", "stability p95 [arcsec/s]", 7.0),
         ("knowledge_error_arcsec_p95", "knowledge p95 [arcsec]", None))
MISSION_COLUMNS = (("knowledge_error_arcsec_p95_nominal", "NOMINAL knowledge p95 [arcsec]"),)


def override(text: str) -> tuple[str, str, Any]:
    """argparse type: SECTION.KEY=VALUE, VALUE read as TOML (a number, true/false, a quoted string)."""
    import tomllib
    key, eq, value = text.partition("=")
    section, dot, name = key.strip().rpartition(".")
    if not (eq and dot and section and name):
        raise argparse.ArgumentTypeError(f"{text!r}: expected SECTION.KEY=VALUE, e.g. adcs.CTRL_FAST=0")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return section, name, parsed


def register(sub) -> None:
    p = command_parser(sub, "seeds", "the mission over seeds 1-10: the per-seed pointing table", __doc__)
    p.add_argument("--scenario", default="mission", help="scenario name or .toml path (default mission)")
    p.add_argument("--seeds", type=run_list, default=list(range(1, 11)), help="seeds, e.g. 1-10 (default) or 1,4,7")
    p.add_argument("--set", type=override, action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="a scenario parameter for every run (repeatable)")
    p.add_argument("--duration", type=finite_positive, default=None, help="cut each run short (simulated s)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    add_engine_args(p)
    p.add_argument("--run-timeout", type=finite_positive, default=3600.0,
                   help="wall seconds one run may take before it counts as failed (default 3600)")
    p.set_defaults(func=run)


def _fmt(v: Any) -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.1f}"


def table(rows: list[dict[str, Any]], prefixes: list[str]) -> str:
    """The markdown table: a row per seed, then the median and the worst over the seeds."""
    cols = [(f"{p}.{m}", f"{p} {title}", lim) for p in prefixes for m, title, lim in TABLE]
    cols += [(m, title, None) for m, title in MISSION_COLUMNS]
    lines = ["| seed | " + " | ".join(c[1] for c in cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for r in rows:
        lines.append(f"| {r['seed']} | " + " | ".join(_fmt(r.get(c[0])) for c in cols) + " |")
    for label, fn in (("median", np.median), ("worst", np.max)):
        cells = []
        for key, _, _ in cols:
            vals = [r[key] for r in rows if isinstance(r.get(key), (int, float))]
            cells.append(_fmt(float(fn(vals))) if vals else "-")
        lines.append(f"| **{label}** | " + " | ".join(cells) + " |")
    lines.append("| limit | " + " | ".join("-" if c[2] is None else f"< {c[2]:g}" for c in cols) + " |")
    passed = [all(isinstance(r.get(k), (int, float)) and r[k] < lim for k, _, lim in cols if lim is not None)
              for r in rows]
    lines.append(f"\n{sum(passed)} of {len(rows)} seeds meet every limit.")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from tools import scenario
    from tools.analysis import outdir
    from tools.campaigns import metrics, task
    from tools.campaigns.engine import Engine
    overrides: dict[str, dict[str, Any]] = {}
    for section, key, value in args.set:
        overrides.setdefault(section, {})[key] = value
    if args.duration is not None:
        overrides.setdefault("scenario", {})["duration_s"] = args.duration
    base = scenario.load(args.scenario, overrides)          # every bad key named before anything runs
    prefixes = metrics.window_prefixes(base.windows)
    specs = [{"run": i, "seed": s, "scenario": args.scenario,
              "overrides": {**overrides, "scenario": {**overrides.get("scenario", {}), "seed": s}}}
             for i, s in enumerate(args.seeds)]
    results: dict[int, dict[str, Any]] = {}
    with outdir.claim(args.out):
        with open(args.out / "summaries.jsonl", "w", encoding="utf-8") as jf, \
                Engine(args.workers, args.scheduler, label="seeds") as engine:
            print(f"{PROG}: {args.scenario}, seeds {args.seeds}, {engine.describe()}", file=sys.stderr, flush=True)

            def on_result(i: int, result: dict[str, Any]) -> None:
                results[i] = result
                jf.write(json.dumps({"seed": args.seeds[i], **result}) + "\n")
                jf.flush()
                print(f"{PROG}: seed {args.seeds[i]} {result.get('status')} {result.get('error', '')}",
                      file=sys.stderr, flush=True)
            engine.run(task.run_one, specs, on_result, args.run_timeout)
        rows = [{"seed": args.seeds[i], "status": results.get(i, {}).get("status", "failed"),
                 **(results.get(i, {}).get("metrics") or {})} for i in range(len(args.seeds))]
        names = ["seed", "status", *metrics.names(base.windows)]
        with open(args.out / "seeds.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=names, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        settings = ", ".join(f"{s}.{k}={v!r}" for s, k, v in args.set) or "none"
        md = table(rows, prefixes)
        (args.out / "seeds.md").write_text(f"Scenario {args.scenario}, overrides: {settings}\n\n{md}", encoding="utf-8")
    print(md)
    return 0 if all(r["status"] == "ok" for r in rows) else 1
