"""Environmental disturbance torques on the spacecraft, as pure functions of body-frame inputs.

Every input is a body-frame (SBC) vector, so nothing here depends on orbit, field or sun code:
the caller rotates ``r``, ``v``, the sun direction and ``B`` into the body frame.  SI units.

gravity gradient (Wie, "Space Vehicle Dynamics and Control", gravity-gradient torque; Markley
    & Crassidis, "Fundamentals of Spacecraft Attitude Determination and Control", Ch. 3)::

        tau = 3 mu / |r|^5  r_sbc x (J r_sbc)

    zero when a principal axis points at nadir; about an axis ``x`` with the nadir vector 45 deg
    between ``y`` and ``z`` it peaks at ``3 mu/|r|^3 (Iyy - Izz)/2`` (2.8e-7 N m at 500 km for
    this inertia, docs/reference.md).
aerodynamic drag, flat-plate facet model (Markley & Crassidis Ch. 3, aerodynamic torque)::

        F_k = -1/2 rho Cd |v|^2 A_k max(0, n_k . v_hat) v_hat,   tau = sum_k l_k x F_k

    ``v`` is the spacecraft velocity relative to the atmosphere, ``l_k`` the lever arm of facet
    ``k``'s centroid from the centre of mass.  No self-shadowing (exact for a convex body).
solar radiation pressure, facet model with absorption, specular and diffuse reflection
    (Markley & Crassidis Ch. 3, solar radiation torque)::

        F_k = -P A_k cos(t_k) [ (1 - rho_s) s_hat + 2 (rho_s cos(t_k) + rho_d / 3) n_k ]

    for ``cos(t_k) = n_k . s_hat > 0``, ``P = 4.56e-6 N/m^2 * (1 AU / d)^2 * sunlit_fraction``.
residual magnetic dipole (Markley & Crassidis Ch. 3): ``tau = m_res x B``.

Geometry note: the default model is the 0.3 x 0.3 x 0.4 m box (docs/reference.md, Z the long axis).
Every face of a box has area times half-depth equal to half the volume, so with uniform
coefficients a box has no drag or radiation torque about its geometric centre: the torque comes
from the offset of that centre (the centre of pressure) from the centre of mass, the parameter
``cp_offset_sbc_m`` (position of the facet model's geometric centre relative to the centre of
mass; lever arm ``l_k = cp_offset + c_k`` with ``c_k`` the facet centroid in the box frame).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Sequence

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

# Earth's gravitational parameter, WGS-84 / EGM-96, m^3/s^2.
MU_EARTH_M3_S2: float = 3.986004418e14
# Solar radiation pressure at 1 AU on an absorbing surface, N/m^2 (brief / docs/reference.md;
# 1367 W/m^2 divided by c).
SOLAR_PRESSURE_1AU_N_M2: float = 4.56e-6
# Flat-plate drag coefficient in free-molecular flow [assumed, the usual value: Wertz,
# "Spacecraft Attitude Determination and Control", 1978, disturbance torques chapter].
DRAG_COEFFICIENT: float = 2.2
# Body box, m (docs/reference.md [assumed]): X 0.3, Y 0.3, Z 0.4.
BOX_SIZE_M: Vec3 = (0.3, 0.3, 0.4)
# Surface optical coefficients of the facets [assumed; the thesis is silent]: specular and
# diffuse reflectivity, the rest absorbed.
SPECULAR_REFLECTIVITY: float = 0.1
DIFFUSE_REFLECTIVITY: float = 0.2


@dataclass(frozen=True)
class Facet:
    """A flat plate: outward unit normal, area (m^2), centroid in the box frame (m), optics."""

    normal_sbc: Vec3
    area_m2: float
    centroid_sbc_m: Vec3
    specular_reflectivity: float = SPECULAR_REFLECTIVITY
    diffuse_reflectivity: float = DIFFUSE_REFLECTIVITY

    def __post_init__(self) -> None:
        n = math.sqrt(sum(float(x) * float(x) for x in self.normal_sbc))
        if len(self.normal_sbc) != 3 or not math.isfinite(n) or abs(n - 1.0) > 1e-9:
            raise ValueError(f"normal_sbc must be a unit 3-vector, got {self.normal_sbc!r}")
        if not (math.isfinite(self.area_m2) and self.area_m2 >= 0.0):
            raise ValueError(f"area_m2 must be finite and >= 0, got {self.area_m2!r}")
        if len(self.centroid_sbc_m) != 3 or not all(math.isfinite(x) for x in self.centroid_sbc_m):
            raise ValueError(f"centroid_sbc_m must be a finite 3-vector, got {self.centroid_sbc_m!r}")
        rs, rd = self.specular_reflectivity, self.diffuse_reflectivity
        if not (0.0 <= rs <= 1.0 and 0.0 <= rd <= 1.0 and rs + rd <= 1.0):
            raise ValueError(f"reflectivities must be in [0, 1] with sum <= 1, got {rs!r}, {rd!r}")


def box_facets(size_m: Sequence[float] = BOX_SIZE_M,
               specular_reflectivity: float = SPECULAR_REFLECTIVITY,
               diffuse_reflectivity: float = DIFFUSE_REFLECTIVITY) -> tuple[Facet, ...]:
    """The six faces of a box centred on the origin, edges along body X, Y, Z (+X, -X, +Y, ...)."""
    lx, ly, lz = (float(x) for x in size_m)
    if not all(math.isfinite(x) and x > 0.0 for x in (lx, ly, lz)):
        raise ValueError(f"size_m must be three positive numbers, got {tuple(size_m)!r}")
    half = (0.5 * lx, 0.5 * ly, 0.5 * lz)
    areas = (ly * lz, lx * lz, lx * ly)
    out = []
    for k in range(3):
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[k] = sign
            c = [0.0, 0.0, 0.0]
            c[k] = sign * half[k]
            out.append(Facet(tuple(n), areas[k], tuple(c),  # type: ignore[arg-type]
                             specular_reflectivity, diffuse_reflectivity))
    return tuple(out)


#: The default body: 0.3 x 0.3 x 0.4 m box, 0.12 m^2 X and Y faces, 0.09 m^2 Z faces.
BOX_FACETS: tuple[Facet, ...] = box_facets()


def gravity_gradient_torque_sbc(r_sbc_m: Sequence[float], inertia_sbc_kgm2: Sequence[Sequence[float]],
                                mu_m3_s2: float = MU_EARTH_M3_S2) -> Vec3:
    """Gravity-gradient torque, N m: ``3 mu / |r|^5 r x (J r)``.

    ``r_sbc_m``: position of the spacecraft from the Earth's centre, body frame.
    """
    rx, ry, rz = (float(x) for x in r_sbc_m)
    r2 = rx * rx + ry * ry + rz * rz
    if not (math.isfinite(r2) and r2 > 0.0):
        raise ValueError(f"r_sbc_m must be a finite non-zero vector, got {tuple(r_sbc_m)!r}")
    j = inertia_sbc_kgm2
    jx = j[0][0] * rx + j[0][1] * ry + j[0][2] * rz
    jy = j[1][0] * rx + j[1][1] * ry + j[1][2] * rz
    jz = j[2][0] * rx + j[2][1] * ry + j[2][2] * rz
    k = 3.0 * mu_m3_s2 / (r2 * r2 * math.sqrt(r2))
    return (k * (ry * jz - rz * jy), k * (rz * jx - rx * jz), k * (rx * jy - ry * jx))


def _lit_facets(facets: Sequence[Facet], ux: float, uy: float, uz: float) -> Iterator[tuple[Facet, float]]:
    """The facets that face the unit direction u (the flow's or the Sun's), each with cos = n . u > 0."""
    for fc in facets:
        n = fc.normal_sbc
        c = n[0] * ux + n[1] * uy + n[2] * uz
        if not c <= 0.0:
            yield fc, c


def aerodynamic_force_torque_sbc(v_rel_sbc_m_s: Sequence[float], density_kg_m3: float,
                                 facets: Sequence[Facet] = BOX_FACETS,
                                 drag_coefficient: float = DRAG_COEFFICIENT,
                                 cp_offset_sbc_m: Sequence[float] = (0.0, 0.0, 0.0)
                                 ) -> tuple[Vec3, Vec3]:
    """Drag force (N) and torque about the centre of mass (N m) from the facet model."""
    if not (math.isfinite(density_kg_m3) and density_kg_m3 >= 0.0):
        raise ValueError(f"density_kg_m3 must be finite and >= 0, got {density_kg_m3!r}")
    if not (math.isfinite(drag_coefficient) and drag_coefficient >= 0.0):
        raise ValueError(f"drag_coefficient must be finite and >= 0, got {drag_coefficient!r}")
    vx, vy, vz = (float(x) for x in v_rel_sbc_m_s)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    if not math.isfinite(speed):
        raise ValueError(f"v_rel_sbc_m_s must be finite, got {tuple(v_rel_sbc_m_s)!r}")
    if speed == 0.0 or density_kg_m3 == 0.0:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    ux, uy, uz = vx / speed, vy / speed, vz / speed
    qd = 0.5 * density_kg_m3 * drag_coefficient * speed * speed
    forces = []
    for fc, c in _lit_facets(facets, ux, uy, uz):
        m = -qd * fc.area_m2 * c
        forces.append((fc.centroid_sbc_m, (m * ux, m * uy, m * uz)))
    return _sum_force_torque(forces, cp_offset_sbc_m)


def aerodynamic_torque_sbc(v_rel_sbc_m_s: Sequence[float], density_kg_m3: float,
                           facets: Sequence[Facet] = BOX_FACETS,
                           drag_coefficient: float = DRAG_COEFFICIENT,
                           cp_offset_sbc_m: Sequence[float] = (0.0, 0.0, 0.0)) -> Vec3:
    """Aerodynamic torque about the centre of mass, N m (see module docstring)."""
    return aerodynamic_force_torque_sbc(v_rel_sbc_m_s, density_kg_m3, facets, drag_coefficient,
                                        cp_offset_sbc_m)[1]


def solar_radiation_force_torque_sbc(sun_sbc: Sequence[float], sunlit_fraction: float = 1.0,
                                     facets: Sequence[Facet] = BOX_FACETS,
                                     cp_offset_sbc_m: Sequence[float] = (0.0, 0.0, 0.0),
                                     sun_distance_au: float = 1.0,
                                     pressure_1au_n_m2: float = SOLAR_PRESSURE_1AU_N_M2
                                     ) -> tuple[Vec3, Vec3]:
    """Radiation force (N) and torque (N m); ``sun_sbc`` points from the spacecraft to the Sun.

    ``sunlit_fraction``: 1 in sunlight, 0 in umbra, between in penumbra.
    """
    if not (math.isfinite(sunlit_fraction) and 0.0 <= sunlit_fraction <= 1.0):
        raise ValueError(f"sunlit_fraction must be in [0, 1], got {sunlit_fraction!r}")
    if not (math.isfinite(sun_distance_au) and sun_distance_au > 0.0):
        raise ValueError(f"sun_distance_au must be positive, got {sun_distance_au!r}")
    if sunlit_fraction == 0.0:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    sx, sy, sz = (float(x) for x in sun_sbc)
    n_s = math.sqrt(sx * sx + sy * sy + sz * sz)
    if not (math.isfinite(n_s) and n_s > 0.0):
        raise ValueError(f"sun_sbc must be a finite non-zero vector, got {tuple(sun_sbc)!r}")
    sx, sy, sz = sx / n_s, sy / n_s, sz / n_s
    p = pressure_1au_n_m2 * sunlit_fraction / (sun_distance_au * sun_distance_au)
    forces = []
    for fc, c in _lit_facets(facets, sx, sy, sz):
        n = fc.normal_sbc
        rs, rd = fc.specular_reflectivity, fc.diffuse_reflectivity
        a = -p * fc.area_m2 * c
        ks = a * (1.0 - rs)
        kn = a * 2.0 * (rs * c + rd / 3.0)
        forces.append((fc.centroid_sbc_m,
                       (ks * sx + kn * n[0], ks * sy + kn * n[1], ks * sz + kn * n[2])))
    return _sum_force_torque(forces, cp_offset_sbc_m)


def solar_radiation_torque_sbc(sun_sbc: Sequence[float], sunlit_fraction: float = 1.0,
                               facets: Sequence[Facet] = BOX_FACETS,
                               cp_offset_sbc_m: Sequence[float] = (0.0, 0.0, 0.0),
                               sun_distance_au: float = 1.0,
                               pressure_1au_n_m2: float = SOLAR_PRESSURE_1AU_N_M2) -> Vec3:
    """Solar-radiation-pressure torque about the centre of mass, N m."""
    return solar_radiation_force_torque_sbc(sun_sbc, sunlit_fraction, facets, cp_offset_sbc_m,
                                            sun_distance_au, pressure_1au_n_m2)[1]


def residual_dipole_torque_sbc(dipole_sbc_am2: Sequence[float], b_sbc_t: Sequence[float]) -> Vec3:
    """Residual magnetic dipole torque, N m: ``m x B`` (dipole A m^2, field T)."""
    mx, my, mz = dipole_sbc_am2
    bx, by, bz = b_sbc_t
    return (my * bz - mz * by, mz * bx - mx * bz, mx * by - my * bx)


def _sum_force_torque(forces: list[tuple[Sequence[float], Vec3]],
                      cp_offset_sbc_m: Sequence[float]) -> tuple[Vec3, Vec3]:
    ox, oy, oz = (float(x) for x in cp_offset_sbc_m)
    fx = fy = fz = tx = ty = tz = 0.0
    for (cx, cy, cz), (gx, gy, gz) in forces:
        lx, ly, lz = cx + ox, cy + oy, cz + oz
        fx, fy, fz = fx + gx, fy + gy, fz + gz
        tx += ly * gz - lz * gy
        ty += lz * gx - lx * gz
        tz += lx * gy - ly * gx
    return (fx, fy, fz), (tx, ty, tz)


__all__ = [
    "MU_EARTH_M3_S2", "SOLAR_PRESSURE_1AU_N_M2", "DRAG_COEFFICIENT", "BOX_SIZE_M",
    "SPECULAR_REFLECTIVITY", "DIFFUSE_REFLECTIVITY", "Facet", "box_facets", "BOX_FACETS",
    "gravity_gradient_torque_sbc", "aerodynamic_force_torque_sbc", "aerodynamic_torque_sbc",
    "solar_radiation_force_torque_sbc", "solar_radiation_torque_sbc", "residual_dipole_torque_sbc",
]
