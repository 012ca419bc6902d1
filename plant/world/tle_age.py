"""An older element set of the truth's orbit: the TLE the OBC holds when the last upload was ``age`` ago.

Truth and OBC both propagate with SGP4 (plant/world/orbit.py, flightsw/adcs/onboard/orbit.py), so the
truth's own TLE onboard gives no orbit-knowledge error at all. In flight the OBC's TLE was fitted some
days before (operators upload every few days) and its error grows with that age, mostly along track,
because the drag it predicts from its B* is not the drag the satellite meets (density model and
solar-activity forecast errors; Vallado & Cefola 2012, "Two-line element sets - practice and use",
IAC-12.C1.6.12, on TLE accuracy and its growth with age). This module builds that element set:

1. Back-propagation, drag included: the elements at ``epoch - age`` whose SGP4 propagation to the
   truth's epoch gives the truth TLE's SGP4 mean elements there (``nm, em, Om, om, mm``, available
   on an sgp4 Satrec after a propagation; the inclination has no secular change in near-Earth SGP4).
   With the truth's B* this is the truth's own past orbit, found by a fixed-point iteration (the map is
   the identity plus ``dM/dn = age``, so it converges in a few passes; ``MAX_ITERATIONS``).
2. The mispredicted drag: that element set carries ``B* (1 + drag_error)``. Propagated to the
   truth's epoch and on through the run, its along-track error grows about as
   ``drag_error x (the drag's own along-track displacement since its epoch)``, quadratic in time.

With ``drag_error = 0`` the result reproduces the truth to the TLE text's resolution (1e-4 deg in
the angles, 12 m along track at 500 km; 1e-8 day in the epoch, 6.6 m): measured in
tests/plant/world/test_tle_age.py. Near-Earth SGP4 only (period below 225 min; deep space refused).
"""
from __future__ import annotations

import math
from datetime import datetime, timedelta, timezone

from sgp4.api import WGS72, Satrec

from plant.world.tle import parse_tle, tle_checksum

MAX_AGE_DAYS = 30.0              # beyond a month a LEO TLE is no longer an orbit-knowledge dispersion
MAX_ITERATIONS = 30
TOLERANCE_RAD = 1e-11            # on the mean angles (0.07 mm); nm to 1e-14 relative
JD_1949_12_31 = 2433281.5        # sgp4init's epoch origin (days since 1949-12-31 00:00 UT)
MIN_PER_DAY = 1440.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _mean_elements(sat: Satrec, tsince_min: float) -> tuple[float, float, float, float, float]:
    err, _r, _v = sat.sgp4_tsince(tsince_min)
    if err:
        raise ValueError(f"TLE: SGP4 fails at {tsince_min / MIN_PER_DAY:.3f} days from the epoch (error {err})")
    return sat.nm, sat.em, sat.Om, sat.om, sat.mm


def _init(sat0: Satrec, epoch_jd: float, bstar: float, no_kozai: float, ecco: float, argpo: float,
          mo: float, nodeo: float) -> Satrec:
    sat = Satrec()
    sat.sgp4init(WGS72, "i", sat0.satnum, epoch_jd - JD_1949_12_31, bstar, sat0.ndot, sat0.nddot, ecco,
                 argpo, sat0.inclo, mo, no_kozai, nodeo)
    return sat


def _bstar_field(value: float) -> str:
    """Columns 54-61 of line 1: sign, five-digit mantissa with an assumed leading point, exponent."""
    if value == 0.0:
        return " 00000-0"
    exp = math.floor(math.log10(abs(value))) + 1
    mant = round(abs(value) / 10.0 ** exp * 1e5)
    if mant >= 100000:
        mant, exp = mant // 10, exp + 1
    if not -9 <= exp <= 9:
        raise ValueError(f"TLE: B* {value:g} does not fit the TLE's exponent field")
    return f"{'-' if value < 0 else ' '}{mant:05d}{'-' if exp < 0 else '+'}{abs(exp)}"


def _with_checksum(line: str) -> str:
    return line[:68] + str(tle_checksum(line))


def _epoch_field(when: datetime) -> str:
    """Columns 19-32 of line 1: two-digit year, day of the year with eight decimals."""
    start = datetime(when.year, 1, 1, tzinfo=timezone.utc)
    day = 1.0 + (when - start).total_seconds() / 86400.0
    text = f"{day:012.8f}"
    if float(text) >= (datetime(when.year + 1, 1, 1) - datetime(when.year, 1, 1)).days + 1.0:
        return _epoch_field(datetime(when.year + 1, 1, 1, tzinfo=timezone.utc))
    return f"{when.year % 100:02d}{text}"


def aged_tle(line1: str, line2: str, age_days: float, drag_error: float = 0.0) -> tuple[str, str]:
    """The truth TLE's orbit as an element set of epoch ``age_days`` earlier, with B* x (1 + drag_error).

    ``age_days`` in [0, MAX_AGE_DAYS]; ``drag_error`` > -1 (the fraction by which the old set's B*
    overestimates the drag). Both zero: the lines unchanged. ValueError naming what is wrong.
    """
    if not (isinstance(age_days, (int, float)) and math.isfinite(age_days) and 0.0 <= age_days <= MAX_AGE_DAYS):
        raise ValueError(f"TLE age: {age_days!r} days, expected 0 .. {MAX_AGE_DAYS:g}")
    if not (isinstance(drag_error, (int, float)) and math.isfinite(drag_error) and drag_error > -1.0):
        raise ValueError(f"TLE drag error: {drag_error!r}, expected a fraction above -1")
    if age_days == 0.0 and drag_error == 0.0:
        return line1, line2
    tle = parse_tle(line1, line2)
    truth = tle.satrec()
    if truth.method != "n":
        raise ValueError("TLE age: a deep-space orbit (period of 225 min or more); only near-Earth SGP4 is aged")
    target = _mean_elements(truth, 0.0)
    truth_epoch = truth.jdsatepoch + truth.jdsatepochF
    # the old epoch as its text gives it (8 decimals of a day), and the exact age that follows
    when = (tle.epoch_utc - timedelta(days=age_days)).astimezone(timezone.utc)
    epoch_text = _epoch_field(when)
    probe = Satrec.twoline2rv(_with_checksum(line1[:18] + epoch_text + line1[32:]), line2, WGS72)
    old_epoch = probe.jdsatepoch + probe.jdsatepochF
    tsince = (truth_epoch - old_epoch) * MIN_PER_DAY
    x = [truth.no_kozai, truth.ecco, truth.argpo, truth.mo, truth.nodeo]
    for _ in range(MAX_ITERATIONS):
        nm, em, om_, om, mm = _mean_elements(_init(truth, old_epoch, truth.bstar, *x), tsince)
        d_n, d_e = target[0] / nm, target[1] - em
        d_node, d_argp, d_m = _wrap(target[2] - om_), _wrap(target[3] - om), _wrap(target[4] - mm)
        x = [x[0] * d_n, max(0.0, x[1] + d_e), x[2] + d_argp, x[3] + d_m, x[4] + d_node]
        if max(abs(d_node), abs(d_argp), abs(d_m)) < TOLERANCE_RAD and abs(d_n - 1.0) < 1e-14:
            break
    else:
        raise ValueError(f"TLE age: the back-propagation over {age_days:g} days did not converge")
    no_kozai, ecco, argpo, mo, nodeo = x
    deg = 180.0 / math.pi
    if ecco >= 1e-7 * 9999999.5:
        raise ValueError(f"TLE age: eccentricity {ecco:g} at the old epoch does not fit the TLE")
    revs = no_kozai * tsince / (2.0 * math.pi)
    l1 = line1[:18] + epoch_text + line1[32:53] + _bstar_field(truth.bstar * (1.0 + drag_error)) + line1[61:]
    rev_number = (tle.revolution_number - int(math.floor(revs))) % 100000
    l2 = (line2[:17] + f"{(nodeo * deg) % 360.0:8.4f}" + " " + f"{round(ecco * 1e7):07d}" + " "
          + f"{(argpo * deg) % 360.0:8.4f}" + " " + f"{(mo * deg) % 360.0:8.4f}" + " "
          + f"{no_kozai * MIN_PER_DAY / (2.0 * math.pi):11.8f}" + f"{rev_number:5d}" + line2[68:])
    l1, l2 = _with_checksum(l1), _with_checksum(l2)
    parse_tle(l1, l2)                     # the text is a valid element set
    return l1, l2
