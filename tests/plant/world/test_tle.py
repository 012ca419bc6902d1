"""TLE parsing and validation (plant/world/tle.py)."""
from datetime import datetime, timezone

import pytest
from hypothesis import given, settings, strategies as st
from sgp4.api import WGS72, Satrec

from plant.world.tle import REFERENCE_TLE_LINE1 as L1, REFERENCE_TLE_LINE2 as L2, parse_tle, tle_checksum


def spec_checksum(line: str) -> int:
    """Checksum as the format documents it: digits count their value, '-' counts one, modulo 10."""
    return sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68]) % 10


def with_field(line: str, first: int, text: str) -> str:
    """Replace 1-based columns starting at ``first`` with ``text`` and fix the checksum."""
    body = line[:first - 1] + text + line[first - 1 + len(text):68]
    return body + str(spec_checksum(body))


def test_reference_tle_matches_the_seed_elements():
    tle = parse_tle(L1, L2)
    # docs/reference.md, "Orbit": epoch 2014-08-01 03:01:16 UTC, i 97.4, RAAN 275.0, argp 57.4,
    # e 0.000092, M 29.3, n 15.2355 rev/day, B* 0.000194
    assert abs((tle.epoch_utc - datetime(2014, 8, 1, 3, 1, 16, tzinfo=timezone.utc)).total_seconds()) < 1e-3
    assert (tle.inclination_deg, tle.raan_deg, tle.arg_perigee_deg, tle.mean_anomaly_deg) == (97.4, 275.0, 57.4, 29.3)
    assert tle.eccentricity == pytest.approx(0.000092, abs=1e-12)
    assert tle.mean_motion_rev_day == 15.2355
    assert tle.bstar_per_earth_radius == pytest.approx(0.000194, rel=1e-12)
    assert tle.catalogue_number == "99999" and tle.classification == "U"


def test_checksums_of_the_reference_lines():
    assert tle_checksum(L1) == spec_checksum(L1) == int(L1[68])
    assert tle_checksum(L2) == spec_checksum(L2) == int(L2[68])


@given(st.text(alphabet="0123456789-+ .ABCU", min_size=68, max_size=68))
def test_checksum_follows_the_format_definition(body):
    assert tle_checksum(body + "0") == spec_checksum(body)


def test_satrec_is_the_one_sgp4_builds_from_the_same_lines():
    ours = parse_tle(L1, L2).satrec()
    ref = Satrec.twoline2rv(L1, L2, WGS72)
    for minutes in (0.0, 47.0, 1440.0):
        assert ours.sgp4_tsince(minutes) == ref.sgp4_tsince(minutes)


@pytest.mark.parametrize("line1, line2, message", [
    (L1, L2[:68] + "3", "TLE line 2: checksum is 3, expected 4"),
    (L1[:68] + "0", L2, "TLE line 1: checksum is 0, expected 9"),
    (L1[:67], L2, "TLE line 1: length is 67 characters, expected 69"),
    (L1, L2 + " ", "TLE line 2: length is 70 characters, expected 69"),
    (L2, L2, "TLE line 1: line number (column 1)"),
])
def test_structural_errors_name_line_and_field(line1, line2, message):
    with pytest.raises(ValueError) as info:
        parse_tle(line1, line2)
    assert message in str(info.value)


@pytest.mark.parametrize("lineno, first, text, field", [
    (2, 9, " 97.4x00", "inclination (columns 9-16)"),
    (2, 9, "197.4000", "inclination (columns 9-16)"),
    (2, 18, "375.0000", "right ascension of the ascending node (columns 18-25)"),
    (2, 27, "00009.0", "eccentricity (columns 27-33)"),
    (2, 53, " 0.0000000", "mean motion (columns 53-63)"),
    (2, 3, "99998", "catalogue number (columns 3-7)"),
    (1, 21, "400.12587963", "epoch day (columns 21-32)"),
    (1, 54, " 194x0-3", "B* drag term (columns 54-61)"),
    (1, 45, " 0000O-0", "second derivative of mean motion (columns 45-52)"),
    (1, 8, "X", "classification (column 8)"),
    (1, 9, "1", "separator (column 9)"),
])
def test_malformed_field_with_valid_checksum_is_refused_by_name(lineno, first, text, field):
    line1 = with_field(L1, first, text) if lineno == 1 else L1
    line2 = with_field(L2, first, text) if lineno == 2 else L2
    with pytest.raises(ValueError) as info:
        parse_tle(line1, line2)
    assert f"TLE line {lineno}: {field}" in str(info.value)
    assert "expected" in str(info.value)


def test_catalogue_mismatch_names_line_2():
    with pytest.raises(ValueError, match=r"TLE line 2: catalogue number .*expected '99999' to match line 1"):
        parse_tle(L1, with_field(L2, 3, "12345"))


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 1), st.integers(0, 68), st.characters(codec="ascii"))
def test_fuzz_single_character_edits_parse_or_raise_valueerror(which, col, ch):
    lines = [L1, L2]
    lines[which] = lines[which][:col] + ch + lines[which][col + 1:]
    try:
        tle = parse_tle(*lines)
    except ValueError as exc:
        assert str(exc).startswith("TLE")
    else:
        assert 0.0 <= tle.eccentricity < 1.0 and tle.mean_motion_rev_day > 0.0
