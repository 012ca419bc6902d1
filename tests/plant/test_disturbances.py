"""Tests of plant.disturbances: gravity gradient, drag, radiation pressure, residual dipole."""
from __future__ import annotations

import math

import numpy as np
import pytest

from plant.disturbances import (
    BOX_FACETS,
    DRAG_COEFFICIENT,
    MU_EARTH_M3_S2,
    SOLAR_PRESSURE_1AU_N_M2,
    Facet,
    aerodynamic_force_torque_sbc,
    aerodynamic_torque_sbc,
    box_facets,
    gravity_gradient_torque_sbc,
    residual_dipole_torque_sbc,
    solar_radiation_force_torque_sbc,
    solar_radiation_torque_sbc,
)

J = ((0.40, 0.0, 0.0), (0.0, 0.45, 0.0), (0.0, 0.0, 0.30))
R_500KM_M = 6378137.0 + 500e3


def test_gravity_gradient_zero_at_principal_alignment():
    for axis in range(3):
        for sign in (1.0, -1.0):
            r = [0.0, 0.0, 0.0]
            r[axis] = sign * R_500KM_M
            assert gravity_gradient_torque_sbc(r, J) == (0.0, 0.0, 0.0)


def test_gravity_gradient_peak_at_45_deg_matches_analytic():
    n2 = MU_EARTH_M3_S2 / R_500KM_M ** 3
    peak = 3.0 * n2 * (0.45 - 0.30) / 2.0
    assert peak == pytest.approx(2.8e-7, rel=0.03)  # docs/reference.md: about 2.8e-7 N m
    angles = np.radians(np.arange(0.0, 90.01, 0.5))
    tx = []
    for a in angles:  # nadir direction rotated in the body Y-Z plane (a rotation about X)
        r = (0.0, R_500KM_M * math.sin(a), R_500KM_M * math.cos(a))
        t = gravity_gradient_torque_sbc(r, J)
        assert t[1] == 0.0 and t[2] == 0.0
        tx.append(t[0])
    tx = np.abs(tx)
    assert angles[int(np.argmax(tx))] == pytest.approx(math.radians(45.0))
    assert tx.max() == pytest.approx(peak, rel=1e-12)
    # inverse-cube law
    r45 = (0.0, math.sqrt(0.5), math.sqrt(0.5))
    t1 = gravity_gradient_torque_sbc([R_500KM_M * c for c in r45], J)[0]
    t2 = gravity_gradient_torque_sbc([2 * R_500KM_M * c for c in r45], J)[0]
    assert t1 / t2 == pytest.approx(8.0, rel=1e-12)


def test_gravity_gradient_rejects_zero_position():
    with pytest.raises(ValueError, match="r_sbc_m"):
        gravity_gradient_torque_sbc((0.0, 0.0, 0.0), J)


def test_box_facets_geometry():
    areas = sorted(f.area_m2 for f in BOX_FACETS)
    assert areas == pytest.approx([0.09, 0.09, 0.12, 0.12, 0.12, 0.12])
    for f in BOX_FACETS:  # centroid on the outward normal at half the box depth
        depth = {0: 0.15, 1: 0.15, 2: 0.2}[int(np.argmax(np.abs(f.normal_sbc)))]
        assert np.allclose(f.centroid_sbc_m, np.array(f.normal_sbc) * depth)


def test_drag_force_head_on_and_oblique():
    rho, v = 3e-12, 7600.0
    f, t = aerodynamic_force_torque_sbc((v, 0.0, 0.0), rho)
    assert f == pytest.approx((-0.5 * rho * DRAG_COEFFICIENT * v * v * 0.12, 0.0, 0.0), rel=1e-12)
    assert t == pytest.approx((0.0, 0.0, 0.0), abs=1e-20)
    # oblique flow: projected area is the sum over wetted faces of A |n . v_hat|
    u = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    f, _ = aerodynamic_force_torque_sbc(tuple(v * u), rho)
    proj = 0.12 * abs(u[0]) + 0.12 * abs(u[1]) + 0.09 * abs(u[2])
    assert np.allclose(f, -0.5 * rho * DRAG_COEFFICIENT * v * v * proj * u, rtol=1e-12)


def test_drag_torque_comes_from_cp_offset():
    rho, rng = 3e-12, np.random.default_rng(1)
    for _ in range(5):
        v = tuple(rng.normal(size=3) * 5000.0)
        f, t = aerodynamic_force_torque_sbc(v, rho)
        assert np.linalg.norm(t) < 1e-14 * np.linalg.norm(f)  # a box about its centre: none
        off = tuple(rng.normal(size=3) * 0.01)
        f, t = aerodynamic_force_torque_sbc(v, rho, cp_offset_sbc_m=off)
        assert np.allclose(t, np.cross(off, f), rtol=1e-10, atol=1e-24)
        assert np.linalg.norm(t) > 0.0
    assert aerodynamic_torque_sbc((7600.0, 0, 0), 0.0, cp_offset_sbc_m=(0, 0, 0.1)) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="density"):
        aerodynamic_torque_sbc((7600.0, 0, 0), -1.0)


def test_single_plate_drag_torque_lever_arm():
    plate = (Facet((1.0, 0.0, 0.0), 0.5, (0.0, 0.2, 0.0)),)
    f, t = aerodynamic_force_torque_sbc((7000.0, 0.0, 0.0), 1e-11, facets=plate)
    assert t == pytest.approx(tuple(np.cross((0.0, 0.2, 0.0), f)), rel=1e-12)
    assert t[2] > 0.0  # drag along -X acting at +Y turns the body positively about Z
    # a plate facing away from the flow feels nothing
    assert aerodynamic_torque_sbc((-7000.0, 0.0, 0.0), 1e-11, facets=plate) == (0.0, 0.0, 0.0)


def test_solar_pressure_absorbing_and_specular_plates():
    p = SOLAR_PRESSURE_1AU_N_M2
    black = (Facet((1.0, 0.0, 0.0), 1.0, (0.0, 0.0, 0.0), 0.0, 0.0),)
    mirror = (Facet((1.0, 0.0, 0.0), 1.0, (0.0, 0.0, 0.0), 1.0, 0.0),)
    white = (Facet((1.0, 0.0, 0.0), 1.0, (0.0, 0.0, 0.0), 0.0, 1.0),)
    assert solar_radiation_force_torque_sbc((1, 0, 0), facets=black)[0] == pytest.approx((-p, 0, 0))
    assert solar_radiation_force_torque_sbc((1, 0, 0), facets=mirror)[0] == pytest.approx((-2 * p, 0, 0))
    assert solar_radiation_force_torque_sbc((1, 0, 0), facets=white)[0] == \
        pytest.approx((-p * (1 + 2 / 3), 0, 0))
    # a mirror at 60 deg incidence: force along the normal only, 2 P A cos^2
    s = (0.5, math.sqrt(3) / 2, 0.0)
    f = solar_radiation_force_torque_sbc(s, facets=mirror)[0]
    assert f == pytest.approx((-2 * p * 0.25, 0.0, 0.0), abs=1e-20)
    # eclipse, penumbra and distance scaling
    assert solar_radiation_torque_sbc((1, 0, 0), 0.0, cp_offset_sbc_m=(0, 0, 0.1)) == (0.0, 0.0, 0.0)
    half = solar_radiation_force_torque_sbc((1, 0, 0), 0.5, facets=black)[0][0]
    far = solar_radiation_force_torque_sbc((1, 0, 0), 1.0, facets=black, sun_distance_au=2.0)[0][0]
    assert half == pytest.approx(-p / 2) and far == pytest.approx(-p / 4)
    with pytest.raises(ValueError, match="sunlit_fraction"):
        solar_radiation_torque_sbc((1, 0, 0), float("nan"))


def test_solar_torque_on_box_from_cp_offset():
    s = np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5])
    f, t = solar_radiation_force_torque_sbc(tuple(s))
    assert np.linalg.norm(t) < 1e-14 * np.linalg.norm(f)
    off = (0.005, -0.01, 0.02)
    f, t = solar_radiation_force_torque_sbc(tuple(s), cp_offset_sbc_m=off)
    assert np.allclose(t, np.cross(off, f), rtol=1e-10, atol=1e-25)
    assert 1e-9 < np.linalg.norm(t) < 1e-7  # ~ P * 0.3 m^2 * 2 cm


def test_facet_validation():
    with pytest.raises(ValueError, match="normal_sbc"):
        Facet((1.0, 1.0, 0.0), 0.1, (0, 0, 0))
    with pytest.raises(ValueError, match="area_m2"):
        Facet((1.0, 0.0, 0.0), -0.1, (0, 0, 0))
    with pytest.raises(ValueError, match="reflectivities"):
        Facet((1.0, 0.0, 0.0), 0.1, (0, 0, 0), 0.7, 0.6)
    with pytest.raises(ValueError, match="size_m"):
        box_facets((0.3, -0.3, 0.4))


def test_residual_dipole_torque():
    m, b = (0.01, -0.02, 0.005), (2e-5, 1e-5, -4e-5)
    t = residual_dipole_torque_sbc(m, b)
    assert np.allclose(t, np.cross(m, b), rtol=1e-14)
    assert abs(np.dot(t, b)) < 1e-22 and abs(np.dot(t, m)) < 1e-22
    assert residual_dipole_torque_sbc(m, tuple(3 * x for x in m)) == pytest.approx((0, 0, 0), abs=1e-30)
