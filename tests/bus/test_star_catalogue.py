"""Synthetic star catalogue: the id -> direction table both sides of the bus share."""
import hashlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bus import star_catalogue as sc
from bus.star_catalogue import (MAX_STARS, StarCatalogue, direction_eci, star_directions_eci,
                                stars_within)

FOV_RADIUS_RAD = math.radians(20.0)        # docs/reference.md: circular FOV of 20 deg radius
STAR_ID_FIELD_MAX = 8191                   # bus/adcs.dbc: STR_STAR*.STAR_ID is 13 bits


def random_unit(rng, n):
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_same_table_every_call_and_after_rebuild():
    a = star_directions_eci()
    assert star_directions_eci() is a
    assert np.array_equal(StarCatalogue().directions_eci, a)
    sc._cached_directions.cache_clear()
    sc.default_star_catalogue.cache_clear()
    try:
        rebuilt = star_directions_eci()
        assert rebuilt is not a and np.array_equal(rebuilt, a)   # bit for bit
    finally:
        sc._cached_directions.cache_clear()
        sc.default_star_catalogue.cache_clear()


def test_same_table_in_a_fresh_interpreter():
    code = ("import hashlib; from bus.star_catalogue import star_directions_eci as s; "
            "print(hashlib.sha256(s().tobytes()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=str(Path(sc.__file__).parents[1]))
    assert out.stdout.strip() == hashlib.sha256(star_directions_eci().tobytes()).hexdigest()


def test_ids_fit_the_13_bit_field():
    d = star_directions_eci()
    assert 3 <= len(d) <= STAR_ID_FIELD_MAX + 1
    assert MAX_STARS == STAR_ID_FIELD_MAX + 1
    big = StarCatalogue(STAR_ID_FIELD_MAX + 1)
    assert big.directions_eci.shape == (8192, 3)
    with pytest.raises(ValueError, match="n_stars"):
        StarCatalogue(STAR_ID_FIELD_MAX + 2)
    for bad in (2, 0, -5, 100.0, True, "4000"):
        with pytest.raises(ValueError, match="n_stars"):
            StarCatalogue(bad)


def test_rows_are_unit_vectors_and_not_degenerate():
    d = star_directions_eci()
    assert d.shape[1] == 3 and d.dtype == np.float64
    assert np.all(np.isfinite(d))
    assert np.max(np.abs(np.linalg.norm(d, axis=1) - 1.0)) < 1e-12
    g = d @ d.T
    np.fill_diagonal(g, -1.0)
    min_sep_deg = math.degrees(math.acos(min(1.0, g.max())))
    assert min_sep_deg > 0.5                               # no duplicates, no blended pairs
    assert np.linalg.norm(d.mean(axis=0)) < 0.01           # spread over the whole sphere


def test_table_is_read_only():
    with pytest.raises(ValueError):
        star_directions_eci()[0, 0] = 1.0


def test_every_20_deg_field_has_enough_stars():
    d = star_directions_eci()
    rng = np.random.default_rng(20150101)
    b = random_unit(rng, 5000)
    counts = (b @ d.T >= math.cos(FOV_RADIUS_RAD)).sum(axis=1)
    assert counts.min() >= 10                # brief: at least ~10 in any field (the tracker needs 3)
    expected = len(d) * (1.0 - math.cos(FOV_RADIUS_RAD)) / 2.0    # uniform density on the sphere
    assert counts.mean() == pytest.approx(expected, rel=0.02)
    assert counts.max() <= 1.15 * expected and counts.min() >= 0.85 * expected   # quasi-uniform


def test_stars_within_matches_brute_force_angles():
    d = star_directions_eci()
    rng = np.random.default_rng(7)
    for b, radius in zip(random_unit(rng, 30), rng.uniform(0.01, 0.6, 30)):
        angles = np.arccos(np.clip(d @ b, -1.0, 1.0))
        # brute force, leaving out stars within 1e-9 rad of the edge (rounding)
        inside = set(np.flatnonzero(angles < radius - 1e-9))
        outside = set(np.flatnonzero(angles > radius + 1e-9))
        got = stars_within(b * 3.7, float(radius))            # any length of boresight
        assert list(got) == sorted(got)
        assert inside <= set(got.tolist()) and not (outside & set(got.tolist()))
        assert got.max(initial=0) <= STAR_ID_FIELD_MAX


def test_direction_eci_is_the_row_of_its_id():
    d = star_directions_eci()
    for sid in (0, 1, 1234, len(d) - 1):
        assert np.array_equal(direction_eci(sid), d[sid])
    assert np.array_equal(direction_eci(np.int64(5)), d[5])
    for bad in (-1, len(d), 2.0, None, True):
        with pytest.raises(ValueError, match="star_id"):
            direction_eci(bad)


def test_bad_queries_name_the_argument():
    with pytest.raises(ValueError, match="boresight_eci"):
        stars_within([0.0, 0.0, 0.0], 0.3)
    with pytest.raises(ValueError, match="boresight_eci"):
        stars_within([float("nan"), 0.0, 1.0], 0.3)
    with pytest.raises(ValueError, match="boresight_eci"):
        stars_within([1.0, 0.0], 0.3)
    for bad in (-0.1, float("nan"), 4.0, "0.3"):
        with pytest.raises(ValueError, match="radius_rad"):
            stars_within([0.0, 0.0, 1.0], bad)


def test_splitmix64_reference_values():
    # Reference outputs of the splitmix64 generator seeded with 0 (Vigna's splitmix64.c): the state
    # advances by the golden gamma before mixing, so the first output is mix(0 + gamma).
    assert sc.splitmix64(0) == 0xE220A8397B1DCDAF
    assert sc.splitmix64(0x9E3779B97F4A7C15) == 0x6E789E6AA1B965F4
