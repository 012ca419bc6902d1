"""``adcs jitter``: the reaction-wheel jitter budget (thesis Sec. 3.7), analytic and measured.

Prints the thesis' Z-axis table, rounded as the thesis prints it; ``--json`` for scripts;
``--simulate`` adds the values measured on the simulated gyrostat (keys ``measured_*``);
``--param NAME=VALUE`` overrides a :class:`plant.jitter.JitterParameters` field.
"""
from __future__ import annotations

import argparse
import json
from dataclasses import fields
from typing import Any

from plant.jitter import (
    BUDGET_KEYS,
    JitterParameters,
    analytic_budget,
    measure_jitter,
    round_like_thesis,
)

_UNITS = {"rad_s": "rad/s", "rad_s2": "rad/s^2", "arcsec_s": "arcsec/s"}


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``jitter`` subcommand; sets ``func=run``."""
    names = ", ".join(f.name for f in fields(JitterParameters))
    p = subparsers.add_parser(
        "jitter", help="reaction-wheel jitter budget (analytic, optionally measured)",
        description="Z-axis reaction-wheel jitter budget of the thesis (static and dynamic "
                    "imbalance, torque ripple, speed resolution) against the 72.8 arcsec/s "
                    "stability requirement.")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--simulate", action="store_true",
                   help="also measure each term on the simulated spacecraft (a few seconds)")
    p.add_argument("--full-precision", action="store_true",
                   help="print the analytic values unrounded (default: the thesis' digits)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help=f"override a parameter (repeatable); names: {names}")
    p.set_defaults(func=run)
    return p


def parameters_from_args(args: argparse.Namespace) -> JitterParameters:
    """Thesis defaults, or ``args.jitter_params`` if a caller set it, with ``--param`` overrides."""
    base = getattr(args, "jitter_params", None) or JitterParameters()
    values: dict[str, Any] = base.to_dict()
    kinds = {f.name: f.type for f in fields(JitterParameters)}
    for item in getattr(args, "param", None) or []:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in kinds:
            raise ValueError(f"--param expects NAME=VALUE with NAME one of {', '.join(kinds)}; "
                             f"got {item!r}")
        try:
            values[name] = int(text) if name == "motor_poles" else float(text)
        except ValueError:
            raise ValueError(f"{name}: not a number: {text!r}") from None
    return JitterParameters(**values)


def run(args: argparse.Namespace) -> int:
    """Print the budget; returns 0 if the total is within the requirement, else 1."""
    params = parameters_from_args(args)
    full = analytic_budget(params)
    shown = full if getattr(args, "full_precision", False) else round_like_thesis(full)
    result: dict[str, Any] = dict(shown)
    measured: dict[str, Any] = {}
    if getattr(args, "simulate", False):
        measured = measure_jitter(params)
        result.update(measured)
    if getattr(args, "json", False):
        print(json.dumps(result, indent=2))
    else:
        print(_table(shown, measured))
    return 0 if full["total_rate_arcsec_s"] <= full["requirement_arcsec_s"] else 1


def _table(shown: dict[str, float], measured: dict[str, Any]) -> str:
    rows = [("quantity", "analytic", "measured", "unit", "axes")]
    for k in BUDGET_KEYS:
        stem, unit = _split_unit(k)
        src = stem.split("_")[0]
        m, axes = "", ""
        if measured and stem.endswith("_rate"):
            mk = f"measured_{src}_rate_arcsec_s"
            if src == "total":
                m = f"{measured[mk]:.4g}"
                axes = "z"
            elif mk in measured:
                m = f"{measured[mk]:.4g}"
                byax = measured[f"measured_{src}_rate_by_axis_arcsec_s"]
                axes = ", ".join(f"{a} {v:.4g}" for a, v in byax.items())
        rows.append((stem.replace("_", " "), f"{shown[k]:g}", m, unit, axes))
    if not measured:
        rows = [(r[0], r[1], r[3]) for r in rows]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _split_unit(key: str) -> tuple[str, str]:
    for suffix, unit in sorted(_UNITS.items(), key=lambda kv: -len(kv[0])):
        if key.endswith("_" + suffix):
            return key[: -len(suffix) - 1], unit
    return key, ""


__all__ = ["register", "run", "parameters_from_args"]
