"""What sign-off needs from a campaign's table: per-metric statistics, pass rates with 95 %
Clopper-Pearson intervals, the worst runs, and Spearman rank correlations against the dispersions.

Pass rate: a run passes a requirement when its metric meets the limit; a failed run (an error)
fails every requirement; a run without the metric (a pass the run did not reach) fails it when the
runs cover the whole scenario and is left out otherwise (a campaign cut short by --duration).
A requirement that no run measured (every run without the figure, none judged) is NOT EVALUATED:
``evaluated`` false, no rate and no interval; it is neither a pass nor a failure.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from tools.campaigns.metrics import Requirement
from tools.campaigns.store import number

CONFIDENCE = 0.95
MIN_PAIRS = 8            # fewer runs with both values: no rank correlation (with 4, rho = +-1 by chance)


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact binomial interval for k successes in n trials (beta quantiles)."""
    from scipy.stats import beta
    if n == 0:
        return (0.0, 1.0)
    a = (1.0 - confidence) / 2
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a, k + 1, n - k))
    return (lo, hi)


def _r(x: float | None, digits: int = 6) -> float | None:
    return None if x is None or not math.isfinite(x) else float(f"{x:.{digits}g}")


def describe(rows: list[dict[str, str]], metric: str, worse_is_high: bool = True) -> dict[str, Any]:
    """n, mean, std, p50, p95, p99, min, max and the worst run of one metric."""
    pairs = [(int(r["run"]), number(r.get(metric, ""))) for r in rows if r["status"] == "ok"]
    pairs = [(k, v) for k, v in pairs if v is not None]
    if not pairs:
        return {"n": 0}
    v = np.array([p[1] for p in pairs])
    worst = max(pairs, key=lambda p: p[1]) if worse_is_high else min(pairs, key=lambda p: p[1])
    return {"n": len(v), "mean": _r(float(v.mean())), "std": _r(float(v.std(ddof=1)) if len(v) > 1 else 0.0),
            "p50": _r(float(np.percentile(v, 50))), "p95": _r(float(np.percentile(v, 95))),
            "p99": _r(float(np.percentile(v, 99))), "min": _r(float(v.min())), "max": _r(float(v.max())),
            "worst_run": worst[0], "worst_value": _r(worst[1])}


def pass_rate(rows: list[dict[str, str]], req: Requirement, full_length: bool) -> dict[str, Any]:
    """Passes, runs judged, rate and its 95 % Clopper-Pearson interval; the failing runs."""
    passed, judged, failing = 0, 0, []
    for r in rows:
        ok = False if r["status"] != "ok" else req.passes(number(r.get(req.metric, "")))
        if ok is None:
            if not full_length:
                continue
            ok = False
        judged += 1
        passed += bool(ok)
        if not ok:
            failing.append(int(r["run"]))
    lo, hi = clopper_pearson(passed, judged)
    return {"requirement": req.text(), "metric": req.metric, "max": req.max, "min": req.min, "source": req.source,
            "evaluated": judged > 0, "passed": passed, "runs": judged, "rate": _r(passed / judged) if judged else None,
            "ci95": [_r(lo, 4), _r(hi, 4)] if judged else None, "failing_runs": failing}


def not_evaluated(stats: dict[str, Any]) -> list[str]:
    """The requirements of ``campaign_stats`` that no run measured."""
    return [q["requirement"] for q in stats["requirements"] if not q["evaluated"]]


def spearman(rows: list[dict[str, str]], params: list[str], metrics: list[str]) -> dict[str, dict[str, Any]]:
    """metric -> parameter -> (rho, p): rank correlation over the runs with both values; constant or
    non-numeric parameters are left out."""
    from scipy.stats import spearmanr
    ok = [r for r in rows if r["status"] == "ok"]
    out: dict[str, dict[str, Any]] = {}
    for m in metrics:
        out[m] = {}
        for p in params:
            pairs = [(number(r.get(p, "")), number(r.get(m, ""))) for r in ok]
            pairs = [(a, b) for a, b in pairs if a is not None and b is not None]
            if len(pairs) < MIN_PAIRS:
                continue
            x, y = np.array(pairs).T
            if np.ptp(x) == 0 or np.ptp(y) == 0:
                continue
            res = spearmanr(x, y)
            out[m][p] = {"rho": _r(float(res.statistic), 3), "p": _r(float(res.pvalue), 3), "n": len(pairs)}
    return out


def campaign_stats(rows: list[dict[str, str]], metric_names: list[str], param_columns: list[str],
                   requirements: list[Requirement], full_length: bool) -> dict[str, Any]:
    """Everything stats.json holds."""
    direction = {r.metric: r.max is not None for r in requirements}
    failed = [r for r in rows if r["status"] != "ok"]
    return {
        "runs": len(rows), "failed": len(failed),
        "failed_runs": [{"run": int(r["run"]), "seed": int(r["seed"]), "error": r["error"]} for r in failed],
        "full_length": full_length,
        "metrics": {m: describe(rows, m, direction.get(m, True)) for m in metric_names},
        "requirements": [pass_rate(rows, req, full_length) for req in requirements],
        "spearman": spearman(rows, param_columns, [r.metric for r in requirements]),
    }
