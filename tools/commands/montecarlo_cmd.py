"""`adcs montecarlo`: a Monte Carlo campaign of the mission on Dask (a LocalCluster, or a cluster).

Each run is the campaign's base scenario with its own seed and dispersed parameters (a campaign
file, or the default campaign: the default mission dispersed, 50 runs; tools/campaigns/campaign.py
says what and why). The flight software starts from the nominal mass model (its EKF learns the
moments in flight) and is told what the campaign calibrates, while the plant is dispersed. Writes
into OUT, as runs complete: runs.csv (one row per run: run, seed, status, the
dispersed values, every metric) and summaries.jsonl; at the end runs.parquet, stats.json,
report.md (pass rates with 95 % Clopper-Pearson intervals, statistics, worst runs, rank
correlations) and plots/. A killed campaign loses only the runs in flight: --resume runs only the
missing ones; --runs 200 --resume after --runs 100 adds runs 100..199 (run k is the same in both).
--only 4,17 --keep-runs re-flies just those runs (the report's worst, say) with their telemetry,
truth and plots kept in OUT/runs/: the same runs as in the whole campaign.
Exit 0 when every run ran (whatever the pass rates), 1 when some run failed with an error.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from tools.commands.cli import finite_positive, index_list, positive_int
from tools.commands.parsers import command_parser

PROG = "adcs montecarlo"


def run_list(text: str) -> list[int]:
    """argparse type: run indices or seeds (``cli.index_list``), at most ``campaign.MAX_RUNS`` of them."""
    from tools.campaigns.campaign import MAX_RUNS
    return index_list(text, MAX_RUNS)


def add_engine_args(p: argparse.ArgumentParser) -> None:
    """--workers / --scheduler, shared by every command that runs on the campaign engine."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes of the local Dask cluster, one thread each (default: the cores)")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                   help="run on an existing Dask cluster (dask scheduler / dask worker, dask-jobqueue, Kubernetes)")


def register(sub) -> None:
    p = command_parser(sub, "montecarlo", "run a Monte Carlo campaign of the mission on Dask", __doc__)
    p.add_argument("--campaign", type=Path, default=None, help="campaign TOML file (default: the default campaign)")
    p.add_argument("--runs", type=positive_int, default=None, help="number of runs (default: the campaign's)")
    p.add_argument("--duration", type=finite_positive, default=None,
                   help="simulated seconds per run (default: the campaign's, else the scenario's)")
    p.add_argument("--out", type=Path, required=True, help="campaign folder")
    add_engine_args(p)
    p.add_argument("--resume", action="store_true", help="continue the campaign in OUT: run only the missing runs")
    p.add_argument("--only", type=run_list, default=None, metavar="K[,K-L]",
                   help="fly only these runs of the campaign, e.g. 4,17 (with --keep-runs: to look into them)")
    p.add_argument("--keep-runs", action="store_true",
                   help="keep each run's artefacts (telemetry.csv, plots, bus log) in OUT/runs/ "
                        "(workers must share that folder)")
    p.add_argument("--bus-log", choices=("none", "gz", "text"), default="none",
                   help="with --keep-runs: each run's bus log (default none)")
    p.add_argument("--run-timeout", type=finite_positive, default=None,
                   help="wall seconds one run may take before it counts as failed (default: max(600, duration))")
    p.set_defaults(func=run)


def _row(result: dict[str, Any], seed: int, values: dict[str, Any]) -> dict[str, Any]:
    summary = result.get("summary") or {}
    timeline = summary.get("mode_timeline") or []
    return {"run": result["run"], "seed": seed, "status": result.get("status", "failed"),
            "error": result.get("error", ""), "wall_s": result.get("wall_s"),
            "final_mode": timeline[-1]["mode"] if timeline else None, **values, **(result.get("metrics") or {})}


def run(args: argparse.Namespace) -> int:
    from tools.analysis import outdir
    from tools.campaigns import campaign as campaign_mod, report, stats, store, task
    from tools.campaigns.engine import Engine
    from tools.campaigns.progress import CampaignProgress
    if args.bus_log != "none" and not args.keep_runs:
        raise ValueError(f"--bus-log {args.bus_log}: needs --keep-runs (otherwise nothing of a run is kept)")
    camp = campaign_mod.load(args.campaign, args.runs, args.duration)
    if args.only is not None and args.only[-1] >= camp.runs:
        raise ValueError(f"--only {args.only[-1]}: the campaign has runs 0..{camp.runs - 1}; expected runs in that "
                         "range (--runs N to have more)")
    sim_s = camp.base["scenario"]["duration_s"]
    timeout = args.run_timeout or max(600.0, sim_s)
    columns = [*store.FIXED, *camp.columns, *camp.metric_names]
    store.check_folder(args.out)                 # before the claim leaves its lock in someone else's folder
    with outdir.claim(args.out):
        journal = store.Journal(args.out, columns, camp.identity_json(), args.resume, camp.seed_of)
        for what in journal.dropped:
            print(f"{PROG}: --resume: {journal.path} dropped {what}", file=sys.stderr)
        try:
            wanted = range(camp.runs) if args.only is None else args.only
            missing = [k for k in wanted if k not in journal.done]
            draws = {k: camp.draw(k) for k in missing}
            keep = str((args.out / "runs").resolve()) if args.keep_runs else None
            specs = [{"run": k, "seed": draws[k][0], "scenario": camp.scenario, "overrides": draws[k][2],
                      "flight_model": camp.flight_model(draws[k][3]), "orbit_metrics": camp.orbit_metrics,
                      "keep_dir": keep, "bus_log": args.bus_log} for k in missing]
            t0 = time.monotonic()
            engine = Engine(args.workers, args.scheduler, label="montecarlo")
            print(f"{PROG}: {camp.source}, scenario {camp.scenario}, {camp.runs} runs of {sim_s:g} s "
                  f"({len(missing)} to run), seed {camp.seed}", file=sys.stderr)
            with engine:
                print(f"{PROG}: {engine.describe()}", file=sys.stderr, flush=True)
                bar = CampaignProgress(PROG, len(wanted), already=len(wanted) - len(missing))

                def on_result(i: int, result: dict[str, Any]) -> None:
                    k = missing[i]
                    result["run"] = k
                    journal.append(_row(result, draws[k][0], draws[k][1]), result.get("summary"))
                    bar.update(result.get("status") == "ok")
                try:
                    engine.run(task.run_one, specs, on_result, timeout, tick=bar.refresh)
                finally:
                    bar.close()
                describe = engine.describe()
            wall = time.monotonic() - t0
        finally:
            journal.close()
        rows = journal.rows(camp.runs)
        store.write_parquet(args.out / "runs.parquet", columns, journal.rows())
        numeric = [c for c in camp.columns if any(store.number(r.get(c, "")) is not None for r in rows)]
        st = stats.campaign_stats(rows, camp.metric_names, numeric, camp.requirements, camp.full_length)
        header = {"campaign": camp.source, "scenario": camp.scenario, "seed": camp.seed, "runs": camp.runs,
                  "simulated_s_per_run": sim_s, "engine": describe,
                  "this_invocation": f"{len(missing)} runs in {wall:.1f} s wall"}
        report.write(args.out, header, rows, st, camp.columns)
    unjudged = stats.not_evaluated(st)
    if unjudged:
        print(f"{PROG}: {len(unjudged)} of {len(st['requirements'])} requirement(s) NOT EVALUATED, no run measured "
              f"them (neither passed nor failed): {'; '.join(unjudged)}", file=sys.stderr)
    print(json.dumps({"runs": st["runs"], "failed": st["failed"],
                      "pass_rates": {q["metric"]: [q["passed"], q["runs"]] if q["evaluated"] else "NOT EVALUATED"
                                     for q in st["requirements"]},
                      "report": str(args.out / "report.md")}))
    return 1 if st["failed"] else 0
