"""The ``adcs orbit`` subcommand (tools/commands/orbit_cmd.py)."""
import argparse
import json
import math

import numpy as np
import pytest
from sgp4.api import WGS72, Satrec, jday
from sgp4.propagation import gstime

import tools.commands.orbit_cmd as orbit_cmd
from plant.world.tle import REFERENCE_TLE_LINE1 as L1, REFERENCE_TLE_LINE2 as L2

KEYS = {"t_s", "r_eci_km", "v_eci_km_s", "r_ecef_km", "lat_deg", "lon_deg", "alt_km", "sun_eci", "eclipse",
        "sunlit_fraction", "b_eci_nt", "b_orc_nt"}


def parser():
    p = argparse.ArgumentParser(prog="adcs")
    orbit_cmd.register(p.add_subparsers(dest="command"))
    return p


def run(argv, capsys):
    args = parser().parse_args(["orbit", *argv])
    assert args.func(args) == 0
    return capsys.readouterr().out


def test_help_names_the_inertial_frame(capsys):
    with pytest.raises(SystemExit):
        parser().parse_args(["orbit", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "ECI" in text and "mean equator and mean equinox of J2000.0" in text


def test_json_rows(capsys):
    rows = json.loads(run(["--json", "--duration", "120", "--step", "60"], capsys))
    assert [row["t_s"] for row in rows] == [0.0, 60.0, 120.0]
    sat = Satrec.twoline2rv(L1, L2, WGS72)
    for row in rows:
        assert set(row) == KEYS
        assert isinstance(row["eclipse"], bool) and 0.0 <= row["sunlit_fraction"] <= 1.0
        assert 6850.0 < np.linalg.norm(row["r_eci_km"]) < 6920.0 and 7.5 < np.linalg.norm(row["v_eci_km_s"]) < 7.7
        assert 480.0 < row["alt_km"] < 530.0
        assert np.linalg.norm(row["sun_eci"]) == pytest.approx(1.0)
        assert np.linalg.norm(row["b_orc_nt"]) == pytest.approx(np.linalg.norm(row["b_eci_nt"]))
        # ECEF against sgp4 and its own GMST, independently of the plant code
        jd, fr = jday(2014, 8, 1, 3, 1, 16.0 + row["t_s"])
        _, r_teme, _ = sat.sgp4(jd, fr)
        g = gstime(jd + fr)
        r_ecef = [math.cos(g) * r_teme[0] + math.sin(g) * r_teme[1],
                  -math.sin(g) * r_teme[0] + math.cos(g) * r_teme[1], r_teme[2]]
        assert np.allclose(row["r_ecef_km"], r_ecef, atol=1e-4)
        assert np.linalg.norm(row["r_eci_km"]) == pytest.approx(np.linalg.norm(r_teme), abs=1e-6)


def test_start_option_shifts_the_time_axis(capsys):
    later = json.loads(run(["--json", "--duration", "0", "--start", "2014-08-01T03:11:16Z"], capsys))
    base = json.loads(run(["--json", "--duration", "600", "--step", "600"], capsys))
    assert len(later) == 1 and later[0]["t_s"] == 0.0
    assert np.allclose(later[0]["r_eci_km"], base[1]["r_eci_km"], atol=1e-6)


def test_table_output(capsys):
    lines = run(["--duration", "300", "--step", "100"], capsys).splitlines()
    assert lines[0].startswith("#") and "J2000" in lines[0]
    assert lines[1].split()[:4] == ["t_s", "lat_deg", "lon_deg", "alt_km"]
    assert len(lines) == 2 + 4


def test_tle_override_is_validated_and_used(capsys):
    bad = L2[:68] + "3"
    args = parser().parse_args(["orbit", "--tle-line1", L1, "--tle-line2", bad])
    with pytest.raises(ValueError, match="TLE line 2: checksum is 3, expected 4"):
        args.func(args)
    args = parser().parse_args(["orbit", "--tle-line1", L1])
    with pytest.raises(ValueError, match="--tle-line1/--tle-line2"):
        args.func(args)
    # a different RAAN (275 -> 95 deg, checksum fixed) moves the orbit to the other side of the Earth
    body = L2[:17] + " 95.0000" + L2[25:68]
    moved = body + str(sum(int(c) if c.isdigit() else c == "-" for c in body) % 10)
    r0 = json.loads(run(["--json", "--duration", "0"], capsys))[0]["r_eci_km"]
    r1 = json.loads(run(["--json", "--duration", "0", "--tle-line1", L1, "--tle-line2", moved], capsys))[0]["r_eci_km"]
    assert np.linalg.norm(np.subtract(r0, r1)) > 1000.0


@pytest.mark.parametrize("argv, option", [
    (["--step", "0"], "--step"), (["--step", "nan"], "--step"), (["--duration", "-1"], "--duration"),
    (["--start", "not-a-date"], "--start"),
])
def test_bad_options_raise_valueerror_naming_them(argv, option):
    args = parser().parse_args(["orbit", *argv])
    with pytest.raises(ValueError, match=option):
        args.func(args)
