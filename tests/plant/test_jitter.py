"""Tests of plant.jitter and tools/commands/jitter_cmd.py against the thesis' published jitter table."""
from __future__ import annotations

import argparse
import dataclasses
import json
import math

import pytest

import tools.commands.jitter_cmd as jitter_cmd
from plant.jitter import (
    BUDGET_KEYS,
    JitterParameters,
    analytic_budget,
    expected_by_axis,
    fit_amplitude,
    measure_jitter,
    round_like_thesis,
)

# Thesis Sec. 3.7 / docs/reference.md: the published table, to the thesis' digits.
THESIS_TABLE = {
    "wheel_speed_rad_s": 418.8,
    "static_accel_rad_s2": 0.012,
    "static_rate_arcsec_s": 5.99,
    "dynamic_accel_rad_s2": 0.0012,
    "dynamic_rate_arcsec_s": 0.6,
    "ripple_rate_arcsec_s": 0.34,
    "resolution_rate_arcsec_s": 3.17,
    "total_rate_arcsec_s": 10.1,
    "requirement_arcsec_s": 72.8,
}


def test_analytic_budget_reproduces_thesis_digits():
    full = analytic_budget()
    assert tuple(full) == BUDGET_KEYS == tuple(THESIS_TABLE)
    assert round_like_thesis(full) == THESIS_TABLE
    # and the unrounded values sit within half a unit of the last printed digit
    assert full["static_rate_arcsec_s"] == pytest.approx(5.99, abs=0.005)
    assert full["total_rate_arcsec_s"] == pytest.approx(10.1, abs=0.05)
    assert full["total_rate_arcsec_s"] < full["requirement_arcsec_s"]


def test_analytic_budget_scales_with_parameters():
    base = analytic_budget()
    p = JitterParameters(static_imbalance_kgm=4.16e-7, inertia_zz_kgm2=0.6, motor_poles=3)
    b = analytic_budget(p)
    assert b["static_rate_arcsec_s"] == pytest.approx(base["static_rate_arcsec_s"], rel=1e-12)
    assert b["dynamic_rate_arcsec_s"] == pytest.approx(base["dynamic_rate_arcsec_s"] / 2, rel=1e-12)
    assert b["ripple_rate_arcsec_s"] == pytest.approx(base["ripple_rate_arcsec_s"], rel=1e-12)
    assert b["resolution_rate_arcsec_s"] == pytest.approx(base["resolution_rate_arcsec_s"] / 2)


def test_fit_amplitude_recovers_a_known_sinusoid_with_offset_and_trend():
    import numpy as np
    t = np.linspace(0.0, 0.3, 400)
    y = 3e-5 * np.sin(418.8 * t + 0.4) + 2e-5 + 1e-4 * t
    assert fit_amplitude(t, y, 418.8) == pytest.approx(3e-5, rel=1e-9)


@pytest.fixture(scope="module")
def measured():
    return measure_jitter()


def test_measured_within_3_percent_on_affected_axes(measured):
    exp = expected_by_axis()
    assert measured["measured_static_axes"] == ["z"]
    assert measured["measured_dynamic_axes"] == ["y", "z"]
    for src in ("static", "dynamic", "ripple", "resolution"):
        by_axis = measured[f"measured_{src}_rate_by_axis_arcsec_s"]
        for ax, value in by_axis.items():
            assert value == pytest.approx(exp[src][ax], rel=0.03), (src, ax)
        # nothing on the axes physics says the source does not act on
        assert measured[f"measured_{src}_off_axes_max_arcsec_s"] < 1e-3 * max(by_axis.values())
    # and against the thesis' published Z numbers directly
    for src in ("static", "dynamic", "ripple", "resolution"):
        assert measured[f"measured_{src}_rate_arcsec_s"] == \
            pytest.approx(THESIS_TABLE[f"{src}_rate_arcsec_s"], rel=0.03), src
    assert measured["measured_total_rate_arcsec_s"] == pytest.approx(10.1, rel=0.03)


def test_measured_follows_non_default_parameters():
    p = JitterParameters(static_imbalance_kgm=1e-6, lever_arm_m=0.05, dynamic_imbalance_kgm2=5e-9,
                         inertia_yy_kgm2=0.6, required_momentum_nms=20e-3, motor_poles=4,
                         speed_resolution_rpm=1.0)
    m, exp = measure_jitter(p), expected_by_axis(p)
    for src in ("static", "dynamic", "ripple", "resolution"):
        for ax, value in m[f"measured_{src}_rate_by_axis_arcsec_s"].items():
            assert value == pytest.approx(exp[src][ax], rel=0.03), (src, ax)
    assert exp["dynamic"]["y"] == pytest.approx(exp["dynamic"]["z"] * 0.3 / 0.6)


@pytest.mark.parametrize("name, value", [
    ("inertia_zz_kgm2", -0.3), ("inertia_xx_kgm2", float("nan")), ("wheel_inertia_kgm2", 0.0),
    ("static_imbalance_kgm", -1e-7), ("required_momentum_nms", float("inf")),
    ("motor_poles", 0), ("ripple_fraction", -0.25), ("lever_arm_m", "0.1"),
])
def test_bad_parameters_raise_naming_them(name, value):
    with pytest.raises(ValueError, match=name):
        JitterParameters(**{name: value})


def test_from_mapping_rejects_unknown_keys():
    assert JitterParameters.from_mapping({"inertia_zz_kgm2": 0.3}) == JitterParameters()
    with pytest.raises(ValueError, match="izz"):
        JitterParameters.from_mapping({"izz": 0.3})


def _cli(*argv: str):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    jitter_cmd.register(sub)
    args = parser.parse_args(["jitter", *argv])
    return args.func(args)


def test_cli_json_prints_exactly_the_thesis_table(capsys):
    assert _cli("--json") == 0
    out = json.loads(capsys.readouterr().out)
    assert out == THESIS_TABLE


def test_cli_table_and_simulate(capsys):
    assert _cli() == 0
    text = capsys.readouterr().out
    assert "5.99" in text and "72.8" in text and "arcsec/s" in text
    assert _cli("--json", "--simulate") == 0
    out = json.loads(capsys.readouterr().out)
    for k, v in THESIS_TABLE.items():
        assert out[k] == v
    assert out["measured_dynamic_axes"] == ["y", "z"]
    assert {"measured_static_rate_arcsec_s", "measured_static_axes", "measured_ripple_rate_arcsec_s",
            "measured_resolution_rate_arcsec_s", "measured_total_rate_arcsec_s"} <= set(out)
    assert all(k in THESIS_TABLE or k.startswith("measured_") for k in out)


def test_cli_bad_param_raises_value_error_naming_it():
    with pytest.raises(ValueError, match="inertia_zz_kgm2"):
        _cli("--param", "inertia_zz_kgm2=-1")
    with pytest.raises(ValueError, match="inertia_yy_kgm2"):
        _cli("--param", "inertia_yy_kgm2=nan")
    with pytest.raises(ValueError, match="NAME=VALUE"):
        _cli("--param", "bogus=1")


def test_cli_uses_caller_parameters_and_reports_requirement(capsys):
    parser = argparse.ArgumentParser()
    jitter_cmd.register(parser.add_subparsers())
    args = parser.parse_args(["jitter", "--json"])
    args.jitter_params = dataclasses.replace(JitterParameters(), requirement_arcsec_s=5.0)
    assert args.func(args) == 1  # total 10.1 exceeds a 5 arcsec/s requirement
    assert json.loads(capsys.readouterr().out)["requirement_arcsec_s"] == 5.0
    assert not math.isnan(analytic_budget(args.jitter_params)["total_rate_arcsec_s"])
