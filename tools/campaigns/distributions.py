"""Distributions of a dispersed parameter: parse and check a spec, draw from it, name its extremes.

    normal    mean (default: the base value), sigma >= 0; truncated at 3 sigma (redrawn beyond)
    uniform   low <= high
    choice    values: a non-empty list (of whole vectors for a vector parameter)
    fixed     value
    rotation  a quaternion parameter only: uniform over all attitudes, or within max_deg of the base
``scale = true`` (normal, uniform) multiplies the base value by the draw: a noise scale factor.
For a vector parameter mean/sigma/low/high may be one number or one per element; elements are
drawn independently, in order.

Every value a distribution can give (each end of a normal's 3 sigma or a uniform's range, after
``scale``; each choice or fixed number) lies within +-``MAX_ABS`` in the parameter's unit: the
largest magnitude any parameter here has a use for (a start time of +-1e12 s is 31,700 years), and
small enough that the plant's products and squares of it stay finite; beyond it a run overflows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bus.checks import is_finite_real
from tools.campaigns.params import Param

KEYS = {"normal": {"mean", "sigma", "scale"}, "uniform": {"low", "high", "scale"}, "choice": {"values"},
        "fixed": {"value"}, "rotation": {"max_deg"}}
TRUNCATION_SIGMA = 3.0
MAX_ABS = 1e12


@dataclass(frozen=True)
class Dispersion:
    """A checked distribution for one parameter."""
    param: Param
    dist: str
    args: dict[str, Any]

    def draw(self, rng: np.random.Generator) -> Any:
        """One value: a scalar, or a tuple for a vector parameter."""
        a, p = self.args, self.param
        if self.dist == "fixed":
            return a["value"]
        if self.dist == "choice":
            return a["values"][int(rng.integers(len(a["values"])))]
        if self.dist == "rotation":
            return _rotation(rng, p.base_value(), a.get("max_deg"))
        n = p.size or 1
        out = []
        for i in range(n):
            if self.dist == "normal":
                mean, sigma = a["mean"][i], a["sigma"][i]
                x = rng.normal(mean, sigma) if sigma > 0 else mean
                while abs(x - mean) > TRUNCATION_SIGMA * sigma:
                    x = rng.normal(mean, sigma)
            else:
                x = rng.uniform(a["low"][i], a["high"][i])
            if a.get("scale"):
                x *= _elements(p)[i]
            out.append(_cast(p, x))
        return tuple(out) if p.size else out[0]

    def extremes(self) -> list[Any]:
        """The values at the ends of the distribution (checked against the schema before any run)."""
        a, p = self.args, self.param
        if self.dist == "fixed":
            return [a["value"]]
        if self.dist == "choice":
            return list(a["values"])
        if self.dist == "rotation":
            return []
        n = p.size or 1
        if self.dist == "normal":
            ends = [[a["mean"][i] + s * TRUNCATION_SIGMA * a["sigma"][i] for i in range(n)] for s in (-1, 1)]
        else:
            ends = [[a["low"][i] for i in range(n)], [a["high"][i] for i in range(n)]]
        if a.get("scale"):
            ends = [[e[i] * _elements(p)[i] for i in range(n)] for e in ends]
        return [tuple(_cast(p, x) for x in e) if p.size else _cast(p, e[0]) for e in ends]


def _elements(p: Param) -> list[float]:
    base = p.base_value()
    return list(base) if p.size else [base]


def _cast(p: Param, x: float) -> Any:
    return int(round(x)) if p.kind is int else float(x)


def _rotation(rng: np.random.Generator, base, max_deg: float | None) -> tuple[float, ...]:
    """A unit quaternion (scalar last): uniform over SO(3) (Shoemake), or within max_deg of ``base``."""
    if max_deg is None:
        u1, u2, u3 = rng.random(3)
        q = (math.sqrt(1 - u1) * math.sin(2 * math.pi * u2), math.sqrt(1 - u1) * math.cos(2 * math.pi * u2),
             math.sqrt(u1) * math.sin(2 * math.pi * u3), math.sqrt(u1) * math.cos(2 * math.pi * u3))
        return q if q[3] >= 0 else tuple(-x for x in q)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    half = math.radians(float(rng.uniform(0.0, max_deg))) / 2
    dq = np.append(axis * math.sin(half), math.cos(half))
    b = np.asarray(base, dtype=float)
    b /= np.linalg.norm(b)
    # Hamilton product dq * b, scalar last
    v1, w1, v2, w2 = dq[:3], dq[3], b[:3], b[3]
    q = np.append(w1 * v2 + w2 * v1 + np.cross(v1, v2), w1 * w2 - v1 @ v2)
    return tuple(float(x) for x in q)


def _per_element(where: str, name: str, value: Any, n: int, problems: list[str]) -> list[float] | None:
    if isinstance(value, list):
        if len(value) != n or not all(is_finite_real(v) for v in value):
            problems.append(f"{where}: {name} must be a number or a list of {n} numbers, got {value!r}")
            return None
        return [float(v) for v in value]
    if not is_finite_real(value):
        problems.append(f"{where}: {name} must be a finite number, got {value!r}")
        return None
    return [float(value)] * n


def _whole(where: str, p: Param, value: Any, problems: list[str]) -> Any:
    """A whole value of the parameter (fixed / choice), type-checked."""
    if p.size:
        if not isinstance(value, list) or len(value) != p.size:
            problems.append(f"{where}: expected a list of {p.size} values, got {value!r}")
            return None
        items = value
    else:
        items = [value]
    for v in items:
        ok = isinstance(v, p.kind) and not (isinstance(v, bool) and p.kind is not bool)
        if p.kind is float and is_finite_real(v):
            ok = True
        if not ok:
            problems.append(f"{where}: expected {p.kind.__name__}, got {v!r}")
            return None
    cast = [float(v) if p.kind is float else v for v in items]
    return tuple(cast) if p.size else cast[0]


def parse(where: str, p: Param, spec: Any, problems: list[str]) -> Dispersion | None:
    """A checked ``Dispersion`` from a campaign entry, or None with the reasons added to ``problems``."""
    if not isinstance(spec, dict) or not isinstance(spec.get("dist"), str) or spec["dist"] not in KEYS:
        problems.append(f"{where}: dist must be one of {', '.join(KEYS)}, got "
                        f"{spec.get('dist') if isinstance(spec, dict) else spec!r}")
        return None
    dist = spec["dist"]
    unknown = sorted(set(spec) - KEYS[dist] - {"dist"})
    if unknown:
        problems.append(f"{where}: unknown key(s) {', '.join(unknown)} for {dist}; expected "
                        f"{', '.join(sorted(KEYS[dist]))}")
        return None
    before = len(problems)
    args: dict[str, Any] = {}
    n = p.size or 1
    if dist in ("normal", "uniform"):
        if p.kind not in (float, int):
            problems.append(f"{where}: {dist} needs a numeric parameter; {p.path} is {p.kind.__name__} "
                            "(use choice or fixed)")
            return None
        if not isinstance(spec.get("scale", False), bool):
            problems.append(f"{where}: scale must be true or false")
        args["scale"] = bool(spec.get("scale", False))
    if dist == "normal":
        if "sigma" not in spec:
            problems.append(f"{where}: normal needs sigma")
            return None
        default_mean = 1.0 if args["scale"] else (list(p.base_value()) if p.size else p.base_value())
        args["mean"] = _per_element(where, "mean", spec.get("mean", default_mean), n, problems)
        args["sigma"] = _per_element(where, "sigma", spec["sigma"], n, problems)
        if args["sigma"] is not None and min(args["sigma"]) < 0:
            problems.append(f"{where}: sigma must be >= 0, got {spec['sigma']!r}")
    elif dist == "uniform":
        if "low" not in spec or "high" not in spec:
            problems.append(f"{where}: uniform needs low and high")
            return None
        args["low"] = _per_element(where, "low", spec["low"], n, problems)
        args["high"] = _per_element(where, "high", spec["high"], n, problems)
        if args["low"] and args["high"] and any(lo > hi for lo, hi in zip(args["low"], args["high"])):
            problems.append(f"{where}: low must be <= high, got {spec['low']!r} .. {spec['high']!r}")
    elif dist == "choice":
        values = spec.get("values")
        if not isinstance(values, list) or not values:
            problems.append(f"{where}: choice needs values, a non-empty list")
            return None
        args["values"] = [_whole(f"{where}.values[{i}]", p, v, problems) for i, v in enumerate(values)]
    elif dist == "fixed":
        if "value" not in spec:
            problems.append(f"{where}: fixed needs value")
            return None
        args["value"] = _whole(f"{where}.value", p, spec["value"], problems)
    elif dist == "rotation":
        if p.size != 4 or p.kind is not float:
            problems.append(f"{where}: rotation is for a quaternion (4 numbers); {p.path} is not one")
        if "max_deg" in spec:
            if not is_finite_real(spec["max_deg"]) or not 0 <= spec["max_deg"] <= 180:
                problems.append(f"{where}: max_deg must be 0 .. 180, got {spec['max_deg']!r}")
            else:
                args["max_deg"] = float(spec["max_deg"])
    if len(problems) != before:
        return None
    worst = _largest(p, dist, args)
    if not worst <= MAX_ABS:
        problems.append(f"{where}: reaches {worst:g}, beyond the +-{MAX_ABS:g} any dispersed value may have "
                        "(the plant's arithmetic would overflow); expected a smaller spread")
        return None
    return Dispersion(p, dist, args)


def _largest(p: Param, dist: str, args: dict[str, Any]) -> float:
    """The largest magnitude ``dist`` can give, computed in floats (inf on overflow) before any cast."""
    if dist in ("fixed", "choice"):
        values = [args["value"]] if dist == "fixed" else args["values"]
        flat = [x for v in values for x in (v if isinstance(v, tuple) else (v,))]
        return max((abs(float(x)) for x in flat if is_finite_real(x)), default=0.0)
    if dist == "rotation":
        return 1.0
    n = p.size or 1
    scale = [abs(float(x)) for x in _elements(p)] if args.get("scale") else [1.0] * n
    if dist == "normal":          # Python floats overflow to inf, they do not raise
        ends = [abs(a) + TRUNCATION_SIGMA * s for a, s in zip(args["mean"], args["sigma"])]
    else:
        ends = [max(abs(lo), abs(hi)) for lo, hi in zip(args["low"], args["high"])]
    return max(e * k for e, k in zip(ends, scale))
