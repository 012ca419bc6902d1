"""Conical and cylindrical Earth shadow (plant/world/eclipse.py) on the reference orbit."""
import math

import numpy as np
import pytest

from plant.world.eclipse import EARTH_SHADOW_RADIUS_M, in_cylindrical_shadow, sunlit_fraction
from plant.world.orbit import Orbit
from plant.world.sun import ASTRONOMICAL_UNIT_M, sun_position_eci_m


@pytest.fixture(scope="module")
def orbit():
    return Orbit()


def geometry(orbit, t):
    r, _ = orbit.eci(t)
    return r, sun_position_eci_m(orbit.tt_centuries(t))


def edges(orbit, predicate, t0, t1, coarse_s=5.0):
    """Times where predicate(t) changes, to 1 ms, with the direction (+1 entering, -1 leaving)."""
    t = np.arange(t0, t1, coarse_s)
    flags = predicate(t)
    out = []
    for i in np.flatnonzero(flags[:-1] != flags[1:]):
        lo, hi = t[i], t[i + 1]
        start = flags[i]
        while hi - lo > 1e-3:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if predicate(np.array([mid]))[0] == start else (lo, mid)
        out.append((0.5 * (lo + hi), 1 if not start else -1))
    return out


def test_conical_agrees_with_cylindrical_entry_and_exit(orbit):
    span = (0.0, 2 * 5671.0)

    def cylinder(t):
        r, s = geometry(orbit, t)
        return in_cylindrical_shadow(r, s)

    def fraction_below(level):
        def predicate(t):
            r, s = geometry(orbit, t)
            return np.atleast_1d(sunlit_fraction(r, s)) < level
        return predicate

    cyl = edges(orbit, cylinder, *span)
    half = edges(orbit, fraction_below(0.5), *span)
    umbra = edges(orbit, fraction_below(1e-12), *span)
    penumbra = edges(orbit, fraction_below(1.0), *span)
    assert len(cyl) == len(half) == len(umbra) == len(penumbra) == 4
    for (tc, dc), (th, dh), (tu, du), (tp, dp) in zip(cyl, half, umbra, penumbra):
        assert dc == dh == du == dp
        assert abs(th - tc) < 2.0                        # "a few seconds": centre of the Sun on the limb
        # the penumbra surrounds the cylinder edge: entered first, umbra last (mirror at exit)
        assert (tp < tc < tu) if dc == 1 else (tu < tc < tp)
        # Sun's disc (0.53 deg) crossing the limb at ~0.064 deg/s, slowed by the 31 deg beta angle
        assert 5.0 < abs(tu - tp) < 20.0


def test_eclipse_duration_matches_circular_orbit_formula(orbit):
    """Shadow fraction of a circular orbit in a cylindrical shadow: (1/pi) acos( sqrt(r^2 - R^2) / (r cos beta) ).

    Derivation: at in-plane angle theta from the anti-Sun direction, r . s_hat = -r cos(beta) cos(theta),
    and the distance from the Earth-Sun line is below R when cos^2(theta) > (r^2 - R^2) / (r^2 cos^2 beta).
    """
    t = np.arange(0.0, orbit.period_s, 1.0)
    r, v = orbit.eci(t)
    s = sun_position_eci_m(orbit.tt_centuries(t))
    shadow_s = np.count_nonzero(np.asarray(sunlit_fraction(r, s)) < 0.5) * 1.0
    h_hat = np.cross(r[0], v[0]) / np.linalg.norm(np.cross(r[0], v[0]))
    beta = math.asin(h_hat @ s[0] / np.linalg.norm(s[0]))
    radius = np.linalg.norm(r, axis=1).mean()
    expected_s = orbit.period_s / math.pi * math.acos(math.sqrt(radius ** 2 - EARTH_SHADOW_RADIUS_M ** 2)
                                                       / (radius * math.cos(beta)))
    assert shadow_s == pytest.approx(expected_s, rel=0.02)
    assert 25.0 < math.degrees(beta) < 35.0              # docs/reference.md: Sun ~30 deg from the plane


def test_simple_geometries():
    sun = np.array([ASTRONOMICAL_UNIT_M, 0.0, 0.0])
    r = EARTH_SHADOW_RADIUS_M + 500e3
    assert sunlit_fraction(np.array([r, 0.0, 0.0]), sun) == 1.0
    assert sunlit_fraction(np.array([-r, 0.0, 0.0]), sun) == 0.0
    assert sunlit_fraction(np.array([0.0, r, 0.0]), sun) == 1.0
    # Sun's centre grazing the limb (line to the Sun tangent to the Earth): half the disc hidden
    grazing = np.array([-math.sqrt(r * r - EARTH_SHADOW_RADIUS_M ** 2), EARTH_SHADOW_RADIUS_M, 0.0])
    assert sunlit_fraction(grazing, sun) == pytest.approx(0.5, abs=0.02)
    assert bool(in_cylindrical_shadow(np.array([-r, 0.0, 0.0]), sun))
    assert not bool(in_cylindrical_shadow(np.array([-r, 1.01 * EARTH_SHADOW_RADIUS_M, 0.0]), sun))
    assert not bool(in_cylindrical_shadow(np.array([r, 0.0, 0.0]), sun))
