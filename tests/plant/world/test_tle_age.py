"""The OBC's older TLE (plant/world/tle_age.py): the truth's orbit, aged, with its drag mispredicted."""
import numpy as np
import pytest
from sgp4.api import WGS72, Satrec

from plant.world.tle import REFERENCE_TLE_LINE1 as L1, REFERENCE_TLE_LINE2 as L2, parse_tle
from plant.world.tle_age import aged_tle


def _errors_m(age_days, drag_error, minutes=(0.0, 65.0, 130.0)):
    """|r_old - r_truth| and its along-track part (m) at these minutes after the truth's epoch."""
    truth = Satrec.twoline2rv(L1, L2, WGS72)
    old = Satrec.twoline2rv(*aged_tle(L1, L2, age_days, drag_error), WGS72)
    offset = (truth.jdsatepoch - old.jdsatepoch + truth.jdsatepochF - old.jdsatepochF) * 1440.0
    out = []
    for m in minutes:
        _, r, v = truth.sgp4_tsince(m)
        _, ro, _ = old.sgp4_tsince(offset + m)
        d = (np.array(ro) - np.array(r)) * 1000.0
        out.append((np.linalg.norm(d), d @ np.array(v) / np.linalg.norm(v)))
    return np.array(out)


def test_no_age_and_no_drag_error_is_the_truth_tle_itself():
    assert aged_tle(L1, L2, 0.0, 0.0) == (L1, L2)


@pytest.mark.parametrize("age, limit_m", [(0.5, 25.0), (3.0, 25.0), (7.0, 25.0), (30.0, 50.0)])
def test_an_old_tle_with_the_true_drag_reproduces_the_truth_to_its_text_resolution(age, limit_m):
    line1, line2 = aged_tle(L1, L2, age, 0.0)
    tle = parse_tle(line1, line2)                     # valid text, checksums included
    assert (parse_tle(L1, L2).epoch_utc - tle.epoch_utc).total_seconds() == pytest.approx(age * 86400.0, abs=1e-3)
    assert tle.bstar_per_earth_radius == parse_tle(L1, L2).bstar_per_earth_radius
    # 1e-4 deg angles (12 m), 1e-8 day epoch (6.6 m); at 30 days SGP4's drag rate, fixed at the old
    # epoch's elements, is a little faster than the truth's at its own (33 m after 130 min, measured)
    assert _errors_m(age, 0.0)[:, 0].max() < limit_m


def test_the_error_of_a_mispredicted_drag_grows_with_the_age_along_track():
    figures = {age: _errors_m(age, 0.3) for age in (1.0, 3.0, 7.0)}
    at_start = [figures[a][0, 0] for a in (1.0, 3.0, 7.0)]
    assert 300.0 < at_start[0] < at_start[1] < at_start[2]          # 0.6, 5.4, 29 km measured
    assert at_start[2] / at_start[0] > 25.0                          # about quadratic in the age
    for f in figures.values():
        assert np.all(np.abs(f[:, 1]) > 0.99 * f[:, 0])              # almost all of it along track
    minus = _errors_m(7.0, -0.3)
    assert np.sign(minus[0, 1]) == -np.sign(figures[7.0][0, 1])      # too little drag: the other way
    assert abs(minus[0, 0] - figures[7.0][0, 0]) < 0.01 * figures[7.0][0, 0]


@pytest.mark.parametrize("age, drag, needle", [(-1.0, 0.0, "expected 0 .. 30"), (31.0, 0.0, "expected 0 .. 30"),
                                               (1.0, -1.0, "above -1"), (float("nan"), 0.0, "TLE age")])
def test_bad_ages_and_drag_errors_are_refused(age, drag, needle):
    with pytest.raises(ValueError, match=needle):
        aged_tle(L1, L2, age, drag)
