"""A run's summary (tools/composition/mission_run.py) as flat metrics, and the requirements they are judged by.

Metric names: the mission figures (``detumble_time_s``, ``sun_tracking_error_deg_p95``, ...) and,
per pass window, ``<mode>.<figure>`` (``imaging.stability_arcsec_s_p95``; a second window of the
same mode is ``imaging2.``). A figure the run did not reach (a window past ``--duration``) is empty.
So are the figures that judge the phases after SAFE (``AFTER_SAFE``) in a run that never left SAFE:
the torquer time is counted in NOMINAL only, the wheels are not used in SAFE and "SAFE entries after
detumbling" has no "after"; an empty figure is a requirement NOT EVALUATED, never a pass (stats.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

MISSION = ("detumble_time_s", "sun_tracking_error_deg_p95", "knowledge_error_arcsec_p95_nominal",
           "torquer_on_time_in_sunlight_s", "wheel_speed_rpm_max", "bus_load_pct")
WINDOW = ("pointing_error_arcsec_p95", "pointing_error_arcsec_max", "stability_arcsec_s_p95",
          "knowledge_error_arcsec_p95", "in_mode_fraction")
COUNTS = ("frames_rejected", "safe_entries")
# the onboard orbit against the truth's: in a campaign's table only when it disperses [onboard_tle]
# (otherwise they are the frames' few metres; the default campaign's table stays as it is)
ORBIT = ("orbit_knowledge_error_m_max", "orbit_reference_error_arcsec_max")
# figures of the phases after SAFE (B-dot detumbling): unmeasured, so empty, in a run that never left it
AFTER_SAFE = ("torquer_on_time_in_sunlight_s", "wheel_speed_rpm_max", "safe_entries")


def window_prefixes(windows: list[dict]) -> list[str]:
    """``imaging``, ``target``, ``imaging2`` ...: one prefix per scenario window, in order."""
    seen: dict[str, int] = {}
    out = []
    for w in windows:
        mode = w["mode"].lower()
        seen[mode] = seen.get(mode, 0) + 1
        out.append(mode if seen[mode] == 1 else f"{mode}{seen[mode]}")
    return out


def names(windows: list[dict], orbit: bool = False) -> list[str]:
    """Every metric of a scenario with these windows, in table order (``orbit``: with ORBIT)."""
    return [*MISSION, *(ORBIT if orbit else ()), *(f"{p}.{f}" for p in window_prefixes(windows) for f in WINDOW),
            *COUNTS]


def flatten(summary: dict, windows: list[dict], orbit: bool = False) -> dict[str, Any]:
    """The metrics of one run (None where the run has no value)."""
    out: dict[str, Any] = {k: summary.get(k) for k in (*MISSION, *ORBIT)}
    for prefix, w in zip(window_prefixes(windows), summary.get("windows", [])):
        for f in WINDOW:
            out[f"{prefix}.{f}"] = w.get(f)
    rejected = summary.get("frames_rejected") or {}
    out["frames_rejected"] = sum(rejected.values()) if isinstance(rejected, dict) else rejected
    timeline = summary.get("mode_timeline") or []
    modes = [seg["mode"] for seg in timeline]
    first_out = next((i for i, m in enumerate(modes) if m != "SAFE"), len(modes))
    out["safe_entries"] = sum(1 for m in modes[first_out:] if m == "SAFE")
    if first_out == len(modes):                 # never left SAFE: the later phases were not flown
        out.update(dict.fromkeys(AFTER_SAFE))
    return {k: out.get(k) for k in names(windows, orbit)}


@dataclass(frozen=True)
class Requirement:
    """``metric`` <= ``max`` (or >= ``min``); ``source`` says where the limit comes from."""
    metric: str
    max: float | None = None
    min: float | None = None
    source: str = ""

    def passes(self, value: Any) -> bool | None:
        """True / False, or None when the run has no value for the metric."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return None
        return (self.max is None or value <= self.max) and (self.min is None or value >= self.min)

    def text(self) -> str:
        parts = ([f"<= {self.max:g}"] if self.max is not None else []) + ([f">= {self.min:g}"] if self.min is not None else [])
        return f"{self.metric} {' and '.join(parts)}"


ORBIT_S = 5671.0        # docs/reference.md: the orbit period (derived)
DEFAULT_REQUIREMENTS = (
    Requirement("imaging.stability_arcsec_s_p95", max=72.8, source="seed: stability requirement"),
    Requirement("target.stability_arcsec_s_p95", max=72.8, source="seed: stability requirement"),
    Requirement("imaging.pointing_error_arcsec_p95", max=70.0, source="thesis result (< 70 arcsec), as a goal"),
    Requirement("target.pointing_error_arcsec_p95", max=70.0, source="thesis result (< 70 arcsec), as a goal"),
    Requirement("detumble_time_s", max=ORBIT_S, source="assumed: detumbled within one orbit"),
    Requirement("sun_tracking_error_deg_p95", max=1.0, source="assumed: power margin"),
    Requirement("torquer_on_time_in_sunlight_s", max=0.0, source="design: momentum dumping in eclipse only"),
    Requirement("wheel_speed_rpm_max", max=3800.0, source="FDIR: momentum dumping threshold"),
    Requirement("frames_rejected", max=0.0, source="design: a clean bus rejects nothing"),
    Requirement("safe_entries", max=0.0, source="no fall back to SAFE after detumbling"),
)


def parse_requirements(raw: Any, known: list[str], problems: list[str]) -> list[Requirement]:
    """``[requirements]`` of a campaign file: ``"metric" = { max = X, min = Y, source = "..." }``."""
    if not isinstance(raw, dict):
        problems.append("[requirements]: expected a table of metric = { max = ..., min = ... }")
        return []
    out = []
    for metric, spec in raw.items():
        where = f"[requirements] {metric}"
        if metric not in known:
            problems.append(f"{where}: no such metric; expected one of {', '.join(known)}")
            continue
        if not isinstance(spec, dict) or not spec.keys() <= {"max", "min", "source"} or not ({"max", "min"} & spec.keys()):
            problems.append(f"{where}: expected {{ max = X }} and/or {{ min = Y }}, optionally source = \"...\"")
            continue
        bad = [k for k in ("max", "min") if k in spec and (not isinstance(spec[k], (int, float))
                                                         or isinstance(spec[k], bool) or not math.isfinite(spec[k]))]
        if bad or not isinstance(spec.get("source", ""), str):
            problems.append(f"{where}: {', '.join(bad) or 'source'} must be a finite number (source a text)")
            continue
        out.append(Requirement(metric, spec.get("max"), spec.get("min"), spec.get("source", "")))
    return out
