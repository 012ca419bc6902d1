"""Two-line element sets: parse, validate, and build an ``sgp4`` Satrec.

Format: NORAD two-line element set, fixed columns (Hoots and Roehrich 1980, Spacetrack Report No. 3,
and the CelesTrak / Space-Track "two-line element set format" documentation).  Columns below are
1-based and inclusive, as those documents count them:

    line 1: 1 line no. | 3-7 catalogue no. | 8 classification | 10-17 international designator |
            19-20 epoch year | 21-32 epoch day of year | 34-43 ndot/2 (rev/day^2) |
            45-52 nddot/6 (rev/day^3, assumed point) | 54-61 B* (1/earth radii, assumed point) |
            63 ephemeris type | 65-68 element set no. | 69 checksum
    line 2: 1 line no. | 3-7 catalogue no. | 9-16 inclination (deg) | 18-25 RAAN (deg) |
            27-33 eccentricity (assumed point) | 35-42 argument of perigee (deg) |
            44-51 mean anomaly (deg) | 53-63 mean motion (rev/day) | 64-68 revolution no. | 69 checksum

Checksum: the sum of all digits of columns 1-68, each minus sign counting 1, modulo 10.
Two-digit epoch years 57-99 are 1957-1999, 00-56 are 2000-2056.
Every error raises ValueError naming the line and field, what was found and what was expected.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

from sgp4.api import WGS72, Satrec

TLE_LINE_LENGTH = 69
MIN_MEAN_MOTION_REV_DAY = 0.0      # exclusive bound; SGP4 needs a positive mean motion
ECCENTRICITY_MAX = 1.0             # exclusive: SGP4 handles closed orbits only
EPOCH_YEAR_PIVOT = 57              # first two-digit year of the 1900s (Sputnik, 1957)
_ALPHA5 = "ABCDEFGHJKLMNPQRSTUVWXYZ"   # Alpha-5 catalogue letters (I and O are not used)

# The reference TLE of the thesis orbit (docs/reference.md): 500 km sun-synchronous, epoch
# 2014-08-01 03:01:16 UTC.
REFERENCE_TLE_LINE1 = "1 99999U 14000A   14213.12587963  .00000000  00000-0  19400-3 0  9999"
REFERENCE_TLE_LINE2 = "2 99999  97.4000 275.0000 0000920  57.4000  29.3000 15.23550000    14"

# 1-based columns that must be blank, per line
_BLANK_COLUMNS = {1: (2, 9, 18, 33, 44, 53, 62, 64), 2: (2, 8, 17, 26, 34, 43, 52)}


@dataclass(frozen=True)
class Tle:
    """A validated two-line element set (angles in degrees, as in the TLE)."""

    line1: str
    line2: str
    catalogue_number: str
    classification: str
    international_designator: str
    epoch_utc: datetime
    ndot_rev_day2: float          # first derivative of mean motion divided by 2
    nddot_rev_day3: float         # second derivative of mean motion divided by 6
    bstar_per_earth_radius: float
    ephemeris_type: int
    element_set_number: int
    inclination_deg: float
    raan_deg: float
    eccentricity: float
    arg_perigee_deg: float
    mean_anomaly_deg: float
    mean_motion_rev_day: float
    revolution_number: int

    def satrec(self) -> Satrec:
        """An sgp4 Satrec initialised from these lines with the WGS-72 constants SGP4 is fitted with."""
        sat = Satrec.twoline2rv(self.line1, self.line2, WGS72)
        if sat.error != 0:
            raise ValueError(f"TLE: SGP4 initialisation failed with error code {sat.error}")
        return sat


def tle_checksum(line: str) -> int:
    """Modulo-10 checksum of columns 1-68: digits count their value, '-' counts 1, all else 0."""
    total = 0
    for ch in line[:TLE_LINE_LENGTH - 1]:
        if "0" <= ch <= "9":
            total += ord(ch) - ord("0")
        elif ch == "-":
            total += 1
    return total % 10


def _field(line: str, first: int, last: int) -> str:
    """Columns first..last (1-based, inclusive)."""
    return line[first - 1:last]


def _error(lineno: int, name: str, first: int, last: int, text: str, expected: str) -> ValueError:
    cols = f"column {first}" if first == last else f"columns {first}-{last}"
    return ValueError(f"TLE line {lineno}: {name} ({cols}) is {text!r}, expected {expected}")


_DECIMAL = re.compile(r"^ *[+-]?([0-9]+\.?[0-9]*|\.[0-9]+) *$")
_INTEGER = re.compile(r"^ *[0-9]+ *$")
_EXPONENT = re.compile(r"^ *([+-]?)([0-9]{1,5})([+-])([0-9]) *$")


def _decimal(line: str, lineno: int, name: str, first: int, last: int, expected: str) -> float:
    text = _field(line, first, last)
    if not _DECIMAL.match(text):
        raise _error(lineno, name, first, last, text, expected)
    return float(text)


def _integer(line: str, lineno: int, name: str, first: int, last: int, blank_ok: bool = False) -> int:
    text = _field(line, first, last)
    if blank_ok and not text.strip():
        return 0
    if not _INTEGER.match(text):
        raise _error(lineno, name, first, last, text, "an unsigned integer")
    return int(text)


def _assumed_point_exponent(line: str, lineno: int, name: str, first: int, last: int) -> float:
    """Fields like ' 19400-3' = +0.19400e-3 (leading decimal point and power of ten assumed)."""
    text = _field(line, first, last)
    m = _EXPONENT.match(text)
    if not m:
        raise _error(lineno, name, first, last, text,
                     "a mantissa with an assumed leading decimal point and a signed exponent, e.g. ' 12345-3'")
    sign, mantissa, exp_sign, exp = m.groups()
    value = float("0." + mantissa) * 10.0 ** (int(exp) if exp_sign == "+" else -int(exp))
    return -value if sign == "-" else value


def _catalogue(line: str, lineno: int) -> str:
    text = _field(line, 3, 7)
    if re.fullmatch(r"[0-9]{5}|[ 0-9]{4}[0-9]", text) or re.fullmatch(f"[{_ALPHA5}][0-9]{{4}}", text):
        return text.strip()
    raise _error(lineno, "catalogue number", 3, 7, text, "5 digits (or an Alpha-5 letter and 4 digits)")


def _angle(line: str, lineno: int, name: str, first: int, last: int, upper: float) -> float:
    value = _decimal(line, lineno, name, first, last, "a number in degrees")
    if not 0.0 <= value <= upper:
        raise _error(lineno, name, first, last, _field(line, first, last), f"a value from 0 to {upper:g} degrees")
    return value


def parse_tle(line1: str, line2: str) -> Tle:
    """Parse and validate a two-line element set; raise ValueError naming the bad line and field."""
    lines = []
    for lineno, line in ((1, line1), (2, line2)):
        if not isinstance(line, str):
            raise ValueError(f"TLE line {lineno}: expected a string, got {type(line).__name__}")
        line = line.rstrip("\r\n")
        if len(line) != TLE_LINE_LENGTH:
            raise ValueError(f"TLE line {lineno}: length is {len(line)} characters, expected {TLE_LINE_LENGTH}")
        for col, ch in enumerate(line, start=1):
            if not " " <= ch <= "~":
                raise _error(lineno, "character", col, col, ch, "a printable ASCII character")
        if line[0] != str(lineno):
            raise _error(lineno, "line number", 1, 1, line[0], f"'{lineno}'")
        for col in _BLANK_COLUMNS[lineno]:
            if line[col - 1] != " ":
                raise _error(lineno, "separator", col, col, line[col - 1], "a blank")
        text = line[TLE_LINE_LENGTH - 1]
        if not "0" <= text <= "9":
            raise _error(lineno, "checksum", 69, 69, text, "a digit")
        expected = tle_checksum(line)
        if int(text) != expected:
            raise ValueError(f"TLE line {lineno}: checksum is {text}, expected {expected}")
        lines.append(line)
    l1, l2 = lines

    cat1, cat2 = _catalogue(l1, 1), _catalogue(l2, 2)
    if cat1 != cat2:
        raise ValueError(f"TLE line 2: catalogue number (columns 3-7) is {cat2!r}, "
                         f"expected {cat1!r} to match line 1")
    classification = _field(l1, 8, 8)
    if classification not in ("U", "C", "S"):
        raise _error(1, "classification", 8, 8, classification, "'U', 'C' or 'S'")

    year2 = _integer(l1, 1, "epoch year", 19, 20)
    epoch_day = _decimal(l1, 1, "epoch day", 21, 32, "a day of year with fraction, e.g. '213.12587963'")
    year = 1900 + year2 if year2 >= EPOCH_YEAR_PIVOT else 2000 + year2
    days_in_year = (datetime(year + 1, 1, 1) - datetime(year, 1, 1)).days
    if not 1.0 <= epoch_day < days_in_year + 1.0:
        raise _error(1, "epoch day", 21, 32, _field(l1, 21, 32), f"a value from 1 to below {days_in_year + 1}")
    epoch_utc = datetime(year, 1, 1, tzinfo=timezone.utc) + timedelta(days=epoch_day - 1.0)

    ndot = _decimal(l1, 1, "first derivative of mean motion", 34, 43, "a signed decimal, e.g. ' .00000000'")
    nddot = _assumed_point_exponent(l1, 1, "second derivative of mean motion", 45, 52)
    bstar = _assumed_point_exponent(l1, 1, "B* drag term", 54, 61)
    ephemeris_type = _integer(l1, 1, "ephemeris type", 63, 63, blank_ok=True)
    element_set = _integer(l1, 1, "element set number", 65, 68, blank_ok=True)

    incl = _angle(l2, 2, "inclination", 9, 16, 180.0)
    raan = _angle(l2, 2, "right ascension of the ascending node", 18, 25, 360.0)
    ecc_text = _field(l2, 27, 33)
    if not re.fullmatch(r"[0-9]{7}", ecc_text):
        raise _error(2, "eccentricity", 27, 33, ecc_text, "7 digits with an assumed leading decimal point")
    ecc = float("0." + ecc_text)
    if not ecc < ECCENTRICITY_MAX:
        raise _error(2, "eccentricity", 27, 33, ecc_text, "a value below 1")
    argp = _angle(l2, 2, "argument of perigee", 35, 42, 360.0)
    mean_anomaly = _angle(l2, 2, "mean anomaly", 44, 51, 360.0)
    mean_motion = _decimal(l2, 2, "mean motion", 53, 63, "a number of revolutions per day")
    if not mean_motion > MIN_MEAN_MOTION_REV_DAY:
        raise _error(2, "mean motion", 53, 63, _field(l2, 53, 63), "a positive number of revolutions per day")
    rev_number = _integer(l2, 2, "revolution number", 64, 68, blank_ok=True)

    return Tle(line1=l1, line2=l2, catalogue_number=cat1, classification=classification,
               international_designator=_field(l1, 10, 17).strip(), epoch_utc=epoch_utc,
               ndot_rev_day2=ndot, nddot_rev_day3=nddot, bstar_per_earth_radius=bstar,
               ephemeris_type=ephemeris_type, element_set_number=element_set,
               inclination_deg=incl, raan_deg=raan, eccentricity=ecc, arg_perigee_deg=argp,
               mean_anomaly_deg=mean_anomaly, mean_motion_rev_day=mean_motion, revolution_number=rev_number)
