"""``adcs orbit``: print the plant's orbit and environment (position, Sun, shadow, field) over time.

Registered by ``tools/commands/cli.py`` through ``register(subparsers)``; ``run(args)`` returns the exit code.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from plant.world.environment import World
from plant.world.timescale import parse_utc
from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2

M_TO_KM = 1e-3
DEFAULT_STEP_S = 60.0
MAX_ROWS = 1_000_000            # refuse runaway output (e.g. a year at 1 s)
ROUNDING_SLACK = 1e-9           # of a step, so that 0.3 / 0.1 still counts 3 whole steps

FRAMES_HELP = (
    "Frames: ECI is the inertial frame of the plant, the mean equator and mean equinox of J2000.0 "
    "(FK5/IAU-1976 precession and IAU-1980 nutation applied to SGP4's TEME output; within 0.1 arcsec "
    "of the GCRF). ECEF is Earth-fixed (GMST rotation of TEME, polar motion neglected). ORC is the "
    "orbit reference frame: z to nadir, y along the negative orbit normal, x = y cross z (about "
    "along the velocity). Latitude, longitude and altitude are WGS-84 geodetic. sun_eci is the unit "
    "vector from the spacecraft to the Sun; eclipse is true when less than half of the solar disc is "
    "visible (conical shadow model); b_*_nt is the IGRF-13 field in nT.")


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``orbit`` subcommand to an argparse subparsers object."""
    parser = subparsers.add_parser(
        "orbit", help="orbit, Sun, eclipse and magnetic field along the orbit (ECI = J2000 mean equator/equinox)",
        description="Propagate the orbit with SGP4 from a TLE and print position, Sun direction, eclipse "
                    "and geomagnetic field at regular steps. " + FRAMES_HELP)
    parser.add_argument("--start", metavar="ISO", default=None,
                        help="scenario start, UTC ISO 8601 (e.g. 2014-08-01T03:01:16Z); default: the TLE epoch")
    parser.add_argument("--duration", metavar="S", type=float, default=None,
                        help="length of the run in seconds; default: one orbit period")
    parser.add_argument("--step", metavar="S", type=float, default=DEFAULT_STEP_S,
                        help=f"output step in seconds (default {DEFAULT_STEP_S:g})")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON list, one object per step, instead of a table")
    parser.add_argument("--tle-line1", metavar="LINE", default=None,
                        help="TLE line 1 (with --tle-line2; default: the reference orbit)")
    parser.add_argument("--tle-line2", metavar="LINE", default=None,
                        help="TLE line 2 (with --tle-line1)")
    parser.set_defaults(func=run)
    return parser


def _times(duration_s: float, step_s: float) -> list[float]:
    if not (math.isfinite(step_s) and step_s > 0.0):
        raise ValueError(f"--step: {step_s!r} must be a positive number of seconds")
    if not (math.isfinite(duration_s) and duration_s >= 0.0):
        raise ValueError(f"--duration: {duration_s!r} must be a non-negative number of seconds")
    n = int(math.floor(duration_s / step_s + ROUNDING_SLACK)) + 1     # include the end when it is a whole step
    if n > MAX_ROWS:
        raise ValueError(f"--duration/--step: {n} rows requested, at most {MAX_ROWS}")
    return [i * step_s for i in range(n)]


def _row(state) -> dict:
    return {
        "t_s": state.t_s,
        "r_eci_km": (state.r_eci_m * M_TO_KM).tolist(),
        "v_eci_km_s": (state.v_eci_m_s * M_TO_KM).tolist(),
        "r_ecef_km": (state.r_ecef_m * M_TO_KM).tolist(),
        "lat_deg": state.lat_deg,
        "lon_deg": state.lon_deg,
        "alt_km": state.alt_m * M_TO_KM,
        "sun_eci": state.sun_eci.tolist(),
        "eclipse": bool(state.eclipse),
        "sunlit_fraction": state.sunlit_fraction,
        "b_eci_nt": state.b_eci_nt.tolist(),
        "b_orc_nt": state.b_orc_nt.tolist(),
    }


def run(args: argparse.Namespace) -> int:
    """Run ``adcs orbit``; bad options raise ValueError naming the option."""
    if (args.tle_line1 is None) != (args.tle_line2 is None):
        raise ValueError("--tle-line1/--tle-line2: give both lines or neither")
    start = None if args.start is None else parse_utc(args.start, "--start")
    world = World(tle_line1=args.tle_line1 or REFERENCE_TLE_LINE1, tle_line2=args.tle_line2 or REFERENCE_TLE_LINE2,
                  start_utc=start)
    duration = world.period_s if args.duration is None else args.duration
    times = _times(duration, args.step)
    out = sys.stdout
    if args.json:
        rows = [json.dumps(_row(world.snapshot(t))) for t in times]
        out.write("[\n" + ",\n".join(rows) + "\n]\n")
        return 0
    out.write(f"# start {world.start_utc.isoformat()}  ECI = J2000 mean equator/equinox; "
              "ORC z nadir, y -orbit normal\n")
    header = (f"{'t_s':>9} {'lat_deg':>8} {'lon_deg':>9} {'alt_km':>8} {'sunlit':>6} {'eclipse':>7} "
              f"{'sun_x_eci':>9} {'sun_y_eci':>9} {'sun_z_eci':>9} {'bx_orc_nT':>10} {'by_orc_nT':>10} "
              f"{'bz_orc_nT':>10} {'b_nT':>8}")
    out.write(header + "\n")
    for t in times:
        s = world.snapshot(t)
        b = s.b_orc_nt
        out.write(f"{s.t_s:9.1f} {s.lat_deg:8.3f} {s.lon_deg:9.3f} {s.alt_m * M_TO_KM:8.3f} "
                  f"{s.sunlit_fraction:6.3f} {'yes' if s.eclipse else 'no':>7} "
                  f"{s.sun_eci[0]:9.5f} {s.sun_eci[1]:9.5f} {s.sun_eci[2]:9.5f} "
                  f"{b[0]:10.1f} {b[1]:10.1f} {b[2]:10.1f} {math.sqrt(b @ b):8.1f}\n")
    return 0
