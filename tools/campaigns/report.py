"""stats.json, report.md and the plots of a campaign (from its table and statistics)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from tools.campaigns.stats import not_evaluated
from tools.campaigns.store import number


def _fmt(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _top(spearman: dict[str, dict[str, Any]], metric: str, n: int = 3) -> list[tuple[str, dict]]:
    items = sorted(spearman.get(metric, {}).items(), key=lambda kv: -abs(kv[1]["rho"] or 0.0))
    return items[:n]


def plots(out: Path, rows: list[dict[str, str]], stats: dict[str, Any]) -> list[Path]:
    """plots/<metric>.png per requirement metric: its CDF with the limit, and the metric against its two
    most rank-correlated dispersed parameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    folder = out / "plots"
    folder.mkdir(exist_ok=True)
    written = []
    ok = [r for r in rows if r["status"] == "ok"]
    for req in stats["requirements"]:
        m = req["metric"]
        vals = sorted(v for v in (number(r.get(m, "")) for r in ok) if v is not None)
        if not vals:            # no CDF of nothing (a requirement NOT EVALUATED has no values)
            continue
        top = _top(stats["spearman"], m, 2)
        fig, axes = plt.subplots(1, 1 + len(top), figsize=(4.5 * (1 + len(top)), 3.6), squeeze=False)
        ax = axes[0][0]
        ax.step(vals, [(i + 1) / len(vals) for i in range(len(vals))], where="post")
        for limit in (req["max"], req["min"]):
            if limit is not None:
                ax.axvline(limit, color="red", linestyle="--", label=f"limit {limit:g}")
        ax.set_xlabel(m)
        ax.set_ylabel("fraction of runs")
        ax.set_title(f"CDF, pass {req['passed']}/{req['runs']}")
        ax.grid(alpha=0.3)
        if req["max"] is not None or req["min"] is not None:
            ax.legend(fontsize=8)
        for ax, (param, corr) in zip(axes[0][1:], top):
            pts = [(number(r.get(param, "")), number(r.get(m, ""))) for r in ok]
            pts = [(a, b) for a, b in pts if a is not None and b is not None]
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=10)
            ax.set_xlabel(param)
            ax.set_ylabel(m)
            ax.set_title(f"Spearman rho {corr['rho']:+.2f}")
            ax.grid(alpha=0.3)
        fig.tight_layout()
        path = folder / f"{m.replace('.', '_')}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def markdown(header: dict[str, Any], rows: list[dict[str, str]], stats: dict[str, Any], params: list[str],
             plot_paths: list[Path], out: Path) -> str:
    by_run = {int(r["run"]): r for r in rows}
    lines = [f"# Monte Carlo campaign: {header['campaign']}", ""]
    lines += [f"- {k}: {v}" for k, v in header.items() if k != "campaign"]
    lines += [f"- runs: {stats['runs']}, failed (errors): {stats['failed']}", ""]
    lines += ["## Pass rates (95 % Clopper-Pearson interval)", "",
              "| requirement | source | passed / runs | rate | 95 % interval |", "|---|---|---|---|---|"]
    for q in stats["requirements"]:
        if not q["evaluated"]:
            lines.append(f"| {q['requirement']} | {q['source']} | NOT EVALUATED: no run measured it | | |")
            continue
        rate = f"{100 * q['rate']:.1f} %"
        ci = f"{100 * q['ci95'][0]:.1f} .. {100 * q['ci95'][1]:.1f} %"
        lines.append(f"| {q['requirement']} | {q['source']} | {q['passed']} / {q['runs']} | {rate} | {ci} |")
    if not stats["full_length"]:
        lines += ["", "Runs were cut short of the scenario (--duration): a run without a figure (a pass it did "
                      "not reach) is left out of that requirement, not counted as failing."]
    lines += ["", "## Metrics", "", "| metric | n | mean | std | p50 | p95 | p99 | worst run (value) |",
              "|---|---|---|---|---|---|---|---|"]
    for m, d in stats["metrics"].items():
        if not d.get("n"):
            lines.append(f"| {m} | 0 | not measured | | | | | |")
            continue
        lines.append(f"| {m} | {d['n']} | {_fmt(d['mean'])} | {_fmt(d['std'])} | {_fmt(d['p50'])} | {_fmt(d['p95'])} "
                     f"| {_fmt(d['p99'])} | {d['worst_run']} ({_fmt(d['worst_value'])}) |")
    lines += ["", "## Worst runs (of each failed requirement)", ""]
    for q in stats["requirements"]:
        d = stats["metrics"].get(q["metric"], {})
        if not d.get("n") or not q["failing_runs"]:
            continue
        r = by_run[d["worst_run"]]
        values = ", ".join(f"{p} = {_fmt(number(r[p]) if number(r[p]) is not None else r[p])}" for p in params)
        verdict = "fails" if d["worst_run"] in q["failing_runs"] else "passes"
        lines.append(f"- **{q['metric']}**: run {d['worst_run']}, seed {r['seed']}, value {_fmt(d['worst_value'])} "
                     f"({verdict} {q['requirement']}); dispersed: {values}")
    unjudged = not_evaluated(stats)
    if not any(q["failing_runs"] for q in stats["requirements"]):
        lines.append("No run fails a requirement." if not unjudged else
                     f"No run fails an evaluated requirement; {len(unjudged)} of {len(stats['requirements'])} "
                     "NOT EVALUATED (no run measured them): " + "; ".join(unjudged) + ".")
    if stats["failed_runs"]:
        lines += ["", "## Failed runs", ""]
        lines += [f"- run {f['run']}, seed {f['seed']}: {f['error']}" for f in stats["failed_runs"]]
    lines += ["", "## Most influential dispersions (Spearman rank correlation)", "",
              "| metric | 1st | 2nd | 3rd |", "|---|---|---|---|"]
    for q in stats["requirements"]:
        top = _top(stats["spearman"], q["metric"])
        cells = [f"{p} ({c['rho']:+.2f}, p {c['p']:.2g})" for p, c in top] + ["-"] * (3 - len(top))
        lines.append(f"| {q['metric']} | " + " | ".join(cells) + " |")
    if plot_paths:
        lines += ["", "## Plots", ""] + [f"![{p.stem}]({p.relative_to(out)})" for p in plot_paths]
    return "\n".join(lines) + "\n"


def write(out: Path, header: dict[str, Any], rows: list[dict[str, str]], stats: dict[str, Any],
          params: list[str]) -> None:
    """stats.json, report.md, plots/."""
    (out / "stats.json").write_text(json.dumps({"campaign": header, **stats}, indent=2) + "\n")
    paths = plots(out, rows, stats)
    (out / "report.md").write_text(markdown(header, rows, stats, params, paths, out))
