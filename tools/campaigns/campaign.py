"""Campaign files, the default campaign, and each run's seed and dispersed values.

A campaign file (TOML)::

    [campaign]
    scenario = "mission"          # a name in tools/scenarios or a .toml path
    seed = 2024                   # the campaign seed
    runs = 50                     # default for --runs
    duration_s = 7800.0           # optional: cut each run short (default: the scenario's)

    [dispersions]                 # parameter path = distribution (tools/campaigns/distributions.py)
    "spacecraft.inertia_kg_m2" = { dist = "normal", sigma = [0.013, 0.015, 0.010] }
    "world.start_utc" = { dist = "uniform", low = 0.0, high = 86400.0 }   # seconds after the base start

    [requirements]                # metric = limit (tools/campaigns/metrics.py); default: DEFAULT_REQUIREMENTS
    "imaging.stability_arcsec_s_p95" = { max = 72.8, source = "seed" }

    [calibration]                 # what the flight software is told of a dispersed parameter
    "star_tracker.boresight_sbc" = { sigma = 4.8e-5 }    # the truth plus a residual of this 1-sigma

Without ``[calibration]`` the flight software keeps the base scenario's value of every parameter it
has a model of (``FLIGHT_MODEL``): the nominal mass model, the nominal tracker mounting. A calibrated
parameter is given to it as the run's true (dispersed) value plus a normal residual per element (an
in-orbit calibration's error, not truncated; each sigma at most 1 % of the parameter's size, so the
told value stays physical); the residual's columns are ``calibration.<path>[i]`` in runs.csv. The
default campaign calibrates the tracker mounting (``DEFAULT_CALIBRATION``); a campaign file
calibrates what its own ``[calibration]`` names.

Run k's seeds are ``SeedSequence(seed).spawn(n)[k]`` for any n > k: its two children give the
dispersion (then calibration) draws and the scenario seed, so run k is the same wherever, whenever and in however
large a campaign it runs. Every key and distribution is checked (and each distribution's extremes
loaded through the scenario schema) before anything runs; all problems are named in one error.
"""
from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tools import scenario as scenario_mod
from tools.campaigns import distributions, metrics, params

CAMPAIGN_KEYS = {"scenario", "seed", "runs", "duration_s", "description"}
SECTIONS = ("campaign", "dispersions", "requirements", "calibration")

#: Scenario parameters the flight software has its own model of, and that model's name in a
#: scenario's ``flight_model`` (tools/composition/flight_system.py reads it).
FLIGHT_MODEL = {"spacecraft.inertia_kg_m2": "inertia_kg_m2",
                "star_tracker.boresight_sbc": "star_tracker_boresight_sbc"}
DEFAULT_RUNS = 50
DEFAULT_SEED = 2024
#: The most runs a campaign may have (file, --runs, --only): 10,000 runs are ~500 CPU-hours of whole
#: missions, beyond any sign-off here; the bound keeps every per-run list the command builds small.
MAX_RUNS = 10_000

# The default mission dispersed as an engineer would (each with its reason). Products of inertia and
# the onboard TLE's age are an option on top of it: tools/campaigns/mass-properties-and-orbit.toml.
DEFAULT_DISPERSIONS: dict[str, dict[str, Any]] = {
    # mass properties: 3 sigma = 10 % of each principal moment; the flight starts from the nominal
    # model (its EKF learns the moments in flight: EKF_J_NOISE)
    "spacecraft.inertia_kg_m2": {"dist": "normal", "sigma": [0.0133, 0.015, 0.010]},
    # residual dipole of a 20 kg satellite, 3 sigma 0.015 A m^2 per axis
    "spacecraft.residual_dipole_am2": {"dist": "normal", "mean": 0.0, "sigma": 0.005},
    # centre of pressure against centre of mass, 3 sigma 15 mm per axis about the assumed 10 mm
    "spacecraft.cp_offset_m": {"dist": "normal", "sigma": 0.005},
    # deployment: any attitude, up to 2.5 deg/s per axis relative to the orbit frame
    "spacecraft.initial_attitude": {"dist": "fixed", "value": "quaternion"},
    "spacecraft.initial_q_bi": {"dist": "rotation"},
    "spacecraft.initial_rate_orc_deg_s": {"dist": "uniform", "low": -2.5, "high": 2.5},
    # magnetometer: residual bias after calibration (3 sigma 300 nT), noise 0.8 .. 1.25 of nominal
    "magnetometer.bias_sbc_nt": {"dist": "normal", "mean": 0.0, "sigma": 100.0},
    "magnetometer.noise_sigma_nt": {"dist": "uniform", "low": 0.8, "high": 1.25, "scale": True},
    "css.noise_sigma": {"dist": "uniform", "low": 0.8, "high": 1.25, "scale": True},
    # star tracker: noise 0.8 .. 1.25 of nominal; mounting misalignment 3 sigma ~0.05 deg per axis
    "star_tracker.across_sigma_deg": {"dist": "uniform", "low": 0.8, "high": 1.25, "scale": True},
    "star_tracker.roll_sigma_deg": {"dist": "uniform", "low": 0.8, "high": 1.25, "scale": True},
    "star_tracker.boresight_sbc": {"dist": "normal", "sigma": 0.0003},
    # wheel bearings: healthy friction up to 0.02 mN m Coulomb, 1e-8 N m s viscous
    "wheel.coulomb_friction_nm": {"dist": "uniform", "low": 0.0, "high": 2e-5},
    "wheel.viscous_friction_nm_s": {"dist": "uniform", "low": 0.0, "high": 1e-8},
    # start time: +-30 s (the pass windows are fixed in scenario time; a whole day moves the target
    # out of reach: give it in a campaign file for a scenario built for it)
    "world.start_utc": {"dist": "uniform", "low": -30.0, "high": 30.0},
}

# What the flight is told after commissioning: the tracker's mounting, calibrated in orbit against
# the imager's ground control points to 10 arcsec (4.8e-5 rad) per axis, 1 sigma (the dispersed
# 0.05 deg misalignment itself is not observable by the ADCS sensors and would be pointing error).
DEFAULT_CALIBRATION: dict[str, dict[str, Any]] = {"star_tracker.boresight_sbc": {"sigma": 4.8e-5}}


@dataclass(frozen=True)
class Calibration:
    """The flight is given ``param``'s true value plus a normal residual of ``sigma`` per element."""
    param: params.Param
    sigma: tuple[float, ...]

    def columns(self) -> list[str]:
        return [f"calibration.{c}" for c in self.param.columns()]


@dataclass
class Campaign:
    """A checked campaign: base scenario, dispersions, requirements, seed."""
    scenario: str
    seed: int
    runs: int
    duration_s: float | None
    dispersions: list[distributions.Dispersion]
    requirements: list[metrics.Requirement]
    calibrations: list[Calibration]
    base: scenario_mod.Scenario = field(repr=False)
    source: str = "default"
    scenario_duration_s: float = 0.0        # the base scenario's own duration (before --duration)

    @property
    def columns(self) -> list[str]:
        """The dispersed-value columns of runs.csv (fixed ones included), then the calibration residuals."""
        return [*(c for d in self.dispersions for c in d.param.columns()),
                *(c for k in self.calibrations for c in k.columns())]

    @property
    def orbit_metrics(self) -> bool:
        """The table has metrics.ORBIT: the campaign disperses the onboard TLE or its base ages it."""
        return _orbit_metrics(self.dispersions, self.base)

    @property
    def metric_names(self) -> list[str]:
        return metrics.names(self.base.windows, self.orbit_metrics)

    @property
    def full_length(self) -> bool:
        """Each run covers the whole scenario (a missing figure is then a failed requirement)."""
        return self.duration_s is None or self.duration_s >= self.scenario_duration_s

    def identity(self) -> dict[str, Any]:
        """What a resumed campaign must share with the one it continues."""
        return {"scenario": self.scenario, "seed": self.seed, "duration_s": self.duration_s,
                "dispersions": [{"path": d.param.path, "dist": d.dist, "args": d.args} for d in self.dispersions],
                "calibration": [{"path": k.param.path, "sigma": k.sigma} for k in self.calibrations]}

    def identity_json(self) -> str:
        return json.dumps(self.identity(), sort_keys=True, default=list)

    def flight_model(self, told: dict[str, Any]) -> dict[str, Any]:
        """What a run's flight software is given: the base scenario's models, with ``told`` (the
        calibrated ones, ``draw(k)``'s last item) over them."""
        base = {name: list(params.resolve(path, self.base).base) for path, name in FLIGHT_MODEL.items()}
        return {**base, "max_dipole_am2": self.base.params("torquer").max_dipole_am2, **told}

    def seed_of(self, k: int) -> int:
        """Run k's scenario seed (the ``seed`` column), without its draws."""
        return _scenario_seed(np.random.SeedSequence(self.seed, spawn_key=(k,)).spawn(2)[1])

    def draw(self, k: int) -> tuple[int, dict[str, Any], dict[str, dict[str, Any]], dict[str, Any]]:
        """Run k: (scenario seed, {column: value}, scenario overrides, the flight's calibrated models)."""
        draws_seq, sim_seq = np.random.SeedSequence(self.seed, spawn_key=(k,)).spawn(2)
        rng = np.random.default_rng(draws_seq)
        seed = _scenario_seed(sim_seq)
        values: dict[str, Any] = {}
        overrides: dict[str, dict[str, Any]] = {"scenario": {"seed": seed}}
        if self.duration_s is not None:
            overrides["scenario"]["duration_s"] = self.duration_s
        for d in self.dispersions:
            v = d.draw(rng)
            params.apply(overrides, d.param, v, self.base)
            for col, x in zip(d.param.columns(), v if d.param.size else [v]):
                values[col] = x
        told: dict[str, Any] = {}
        for c in self.calibrations:
            p = c.param
            true = overrides.get(p.section, {}).get(p.key, p.base)
            residual = rng.normal(0.0, c.sigma)
            told[FLIGHT_MODEL[f"{p.section}.{p.key}"]] = [float(x + e) for x, e in zip(true, residual)]
            values.update(zip(c.columns(), residual.tolist()))
        return seed, values, overrides, told


def _scenario_seed(seq: np.random.SeedSequence) -> int:
    return int(seq.generate_state(1, np.uint64)[0]) & (2**63 - 1)


def _orbit_metrics(disps: list[distributions.Dispersion], base: scenario_mod.Scenario) -> bool:
    return (any(d.param.section == "onboard_tle" for d in disps)
            or any(v != 0.0 for v in base["onboard_tle"].values()))


def _problems_to_error(source: str, problems: list[str]) -> ValueError:
    return ValueError(f"{source}: {len(problems)} problem(s): " + "; ".join(problems))


def _calibrations(raw: Any, base: scenario_mod.Scenario, problems: list[str]) -> list[Calibration]:
    """``[calibration]``: path = { sigma = number or one per element } for a FLIGHT_MODEL vector."""
    if not isinstance(raw, dict):
        problems.append("[calibration]: expected a table of \"section.key\" = { sigma = ... }")
        return []
    out = []
    for path, spec in raw.items():
        where = f"[calibration] {path}"
        whole = path.split("[")[0]                # TOML keys are strings
        if whole not in FLIGHT_MODEL:
            problems.append(f"{where}: the flight software has no model of it; expected one of "
                            f"{', '.join(FLIGHT_MODEL)}")
            continue
        if whole != path:
            problems.append(f"{where}: the flight is told the whole vector; name {whole}")
            continue
        try:
            p = params.resolve(path, base)
        except ValueError as exc:
            problems.append(f"[calibration] {exc}")
            continue
        limit = 0.01 * float(np.linalg.norm(p.base))
        sigma = spec.get("sigma") if isinstance(spec, dict) and set(spec) == {"sigma"} else None
        sigma = [sigma] * p.length if isinstance(sigma, (int, float)) and not isinstance(sigma, bool) else sigma
        if not (isinstance(sigma, list) and len(sigma) == p.length and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and 0.0 <= x <= limit for x in sigma)):
            problems.append(f"{where}: expected {{ sigma = a number or a list of {p.length}, each 0 .. {limit:g} "
                            f"(1 % of the parameter's size) }}, got {spec!r}")
            continue
        out.append(Calibration(p, tuple(float(x) for x in sigma)))
    return out


def build(scenario_name: str, seed: int, runs: int, duration_s: float | None, raw_dispersions: Any,
          raw_requirements: Any | None, source: str, raw_calibration: Any = None) -> Campaign:
    """A checked campaign from its parts; ValueError naming every bad key and distribution."""
    over = {"scenario": {"duration_s": duration_s}} if duration_s is not None else None
    base = scenario_mod.load(scenario_name, over)
    if base["scenario"]["kind"] != "mission":
        raise ValueError(f"{source}: scenario {base.name} is of kind {base['scenario']['kind']}; "
                         "a campaign runs a mission-kind scenario")
    problems: list[str] = []
    if not isinstance(raw_dispersions, dict):
        raise _problems_to_error(source, ["[dispersions]: expected a table of \"section.key\" = { dist = ... }"])
    disps: list[distributions.Dispersion] = []
    whole: set[tuple[str, str]] = set()
    elements: set[tuple[str, str]] = set()
    for path, spec in raw_dispersions.items():
        where = f"[dispersions] {path}"
        try:
            p = params.resolve(path, base)
        except ValueError as exc:
            problems.append(f"[dispersions] {exc}")
            continue
        (elements if p.index is not None else whole).add((p.section, p.key))
        d = distributions.parse(where, p, spec, problems)
        if d is not None:
            disps.append(d)
    for section, key in sorted(whole & elements):
        problems.append(f"[dispersions] {section}.{key}: dispersed both whole and by element")
    requirements = (list(metrics.DEFAULT_REQUIREMENTS) if raw_requirements is None
                    else metrics.parse_requirements(raw_requirements, metrics.names(base.windows, _orbit_metrics(disps, base)),
                                                problems))
    calibrations = _calibrations({} if raw_calibration is None else raw_calibration, base, problems)
    problems += _check_extremes(disps, base, scenario_name, over)
    if problems:
        raise _problems_to_error(source, problems)
    full = scenario_mod.load(scenario_name)["scenario"]["duration_s"] if over else base["scenario"]["duration_s"]
    return Campaign(scenario_name, seed, runs, duration_s, disps, requirements, calibrations, base, source, full)


def _check_extremes(disps: list[distributions.Dispersion], base: scenario_mod.Scenario, name: str,
                    over: dict | None) -> list[str]:
    """Each distribution's ends loaded through the scenario schema (its ranges, its dataclass checks)."""
    from flightsw.adcs.app import AdcsApp
    bounds = {p.name: p for p in AdcsApp.PARAMS}
    fixed: dict[str, dict[str, Any]] = {}
    for d in disps:                          # fixed values apply to every run, so to every check
        if d.dist == "fixed":
            params.apply(fixed, d.param, d.args["value"], base)
    problems = []
    attitude = fixed.get("spacecraft", {}).get("initial_attitude", base.params("spacecraft").initial_attitude)
    for d in disps:
        p = d.param
        if p.section == "spacecraft" and p.key == "initial_q_bi" and attitude != "quaternion":
            problems.append(f"[dispersions] {p.path}: has no effect unless spacecraft.initial_attitude is "
                            "\"quaternion\" (fix it with { dist = \"fixed\", value = \"quaternion\" })")
        for value in d.extremes()[:16]:
            if p.section == "adcs":
                b = bounds[p.key]
                if not b.minimum <= value <= b.maximum:
                    problems.append(f"[dispersions] {p.path}: reaches {value:g}, outside the parameter's "
                                    f"bounds {b.minimum:g} .. {b.maximum:g}")
                    break
                continue
            trial = json.loads(json.dumps(fixed))
            for section, values in (over or {}).items():
                trial.setdefault(section, {}).update(values)
            try:
                params.apply(trial, p, value, base)
                loaded = scenario_mod.load(name, trial)
                if p.section == "world":          # the dates the plant's and the flight's models hold
                    _build_world(loaded)
            except ValueError as exc:
                problems.append(f"[dispersions] {p.path} = {value!r} (an end of its {d.dist}): {exc}")
                break
    return problems


def _build_world(scn: scenario_mod.Scenario) -> None:
    """The plant's world and the flight's orbit and time models of ``scn`` (ValueError naming the section)."""
    from bus.catalogue import default_catalogue
    from tools.composition.flight_system import build_flight
    from tools.composition.plant_system import make_world
    make_world(scn)
    build_flight(default_catalogue(), scn)


def load(path: Path | None, runs: int | None = None, duration_s: float | None = None) -> Campaign:
    """The campaign in ``path`` (None: the default campaign); ``runs`` / ``duration_s`` override the file."""
    if runs is not None and not 1 <= runs <= MAX_RUNS:
        raise ValueError(f"--runs {runs}: expected 1 .. {MAX_RUNS} (campaign.MAX_RUNS)")
    if path is None:
        return build("mission", DEFAULT_SEED, runs or DEFAULT_RUNS, duration_s, DEFAULT_DISPERSIONS, None,
                     "default campaign", DEFAULT_CALIBRATION)
    if not path.is_file():
        raise FileNotFoundError(f"campaign file not found: {path}")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    problems = []
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        problems.append(f"unknown section(s) {', '.join(unknown)}; expected {', '.join(SECTIONS)}")
    head = raw.get("campaign", {})
    if not isinstance(head, dict):
        head = {}
        problems.append("[campaign]: expected a table")
    bad = sorted(set(head) - CAMPAIGN_KEYS)
    if bad:
        problems.append(f"[campaign]: unknown key(s) {', '.join(bad)}; expected {', '.join(sorted(CAMPAIGN_KEYS))}")
    scn = head.get("scenario", "mission")
    seed = head.get("seed", DEFAULT_SEED)
    file_runs = head.get("runs", DEFAULT_RUNS)
    dur = head.get("duration_s")
    if not isinstance(scn, str):
        problems.append(f"[campaign].scenario: expected a scenario name or path, got {scn!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        problems.append(f"[campaign].seed: expected an integer >= 0, got {seed!r}")
    if not isinstance(file_runs, int) or isinstance(file_runs, bool) or not 1 <= file_runs <= MAX_RUNS:
        problems.append(f"[campaign].runs: expected an integer 1 .. {MAX_RUNS}, got {file_runs!r}")
    if dur is not None and (not isinstance(dur, (int, float)) or isinstance(dur, bool) or not dur > 0):
        problems.append(f"[campaign].duration_s: expected a number > 0, got {dur!r}")
    if problems:
        raise _problems_to_error(str(path), problems)
    if isinstance(scn, str) and not Path(scn).is_absolute() and scn.endswith(".toml"):
        scn = str((path.parent / scn).resolve())
    return build(scn, seed, runs or file_runs, duration_s if duration_s is not None else
                 (float(dur) if dur is not None else None), raw.get("dispersions", {}),
                 raw.get("requirements"), str(path), raw.get("calibration"))
