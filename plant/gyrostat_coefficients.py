"""The gyrostat's constant coefficients, derived once from its parameters (plant/dynamics.py).

``J_eff = J - sum_i Iw_i a_i a_i^T`` (the inertia the body rate sees, rotors free) and its inverse,
the wheel spin axes ``a_i`` (rows), the rotor axial inertias ``Iw_i`` (kg m^2), each wheel's
transverse basis ``(u_i, v_i)`` (:func:`plant.wheel_disturbances.transverse_basis`) and its position
from the centre of mass (m, body frame).  The three matrices also flat, row-major: the unrolled RK4
step (plant/gyrostat_rk4.py) unpacks them so, and the C twin (plant/c/gyrostat.c) takes them so.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

from plant.wheel_disturbances import transverse_basis

if TYPE_CHECKING:
    from plant.quaternion import Mat3, Vec3


@dataclass(frozen=True)
class GyrostatCoefficients:
    """What every step of one gyrostat reads and never changes (SI units, body frame)."""

    jeff: Mat3
    kinv: Mat3                  # J_eff^-1
    axes: Mat3
    iw: Vec3
    basis: tuple[tuple[Vec3, Vec3], ...]
    pos: Mat3
    jeff_flat: tuple[float, ...]
    kinv_flat: tuple[float, ...]
    axes_flat: tuple[float, ...]

    @classmethod
    def of(cls, jeff: Mat3, wheel_axes: Sequence[Sequence[float]], wheel_inertia: Sequence[float],
           wheel_positions: Sequence[Sequence[float]]) -> GyrostatCoefficients:
        """The coefficients from ``J_eff``, the wheel axes (rows), the rotor inertias and the wheel
        positions of checked parameters (plant/dynamics.py ``GyrostatParameters``)."""
        kinv = _inv3(jeff)
        axes: Mat3 = tuple(tuple(float(x) for x in r) for r in wheel_axes)  # type: ignore[assignment]
        return cls(jeff, kinv, axes,
                   tuple(float(x) for x in wheel_inertia),  # type: ignore[arg-type]
                   tuple(transverse_basis(a) for a in axes),
                   tuple(tuple(float(x) for x in r) for r in wheel_positions),  # type: ignore[arg-type]
                   _flat(jeff), _flat(kinv), _flat(axes))


def _flat(m: Mat3) -> tuple[float, ...]:
    return tuple(x for r in m for x in r)


def _inv3(m: Sequence[Sequence[float]]) -> Mat3:
    """Inverse of a 3x3 matrix by its cofactors (the adjugate over the determinant)."""
    (a, b, c), (d, e, f), (g, h, i) = m
    c00, c01, c02 = e * i - f * h, c * h - b * i, b * f - c * e
    c10, c11, c12 = f * g - d * i, a * i - c * g, c * d - a * f
    c20, c21, c22 = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * c00 + b * c10 + c * c20
    return ((c00 / det, c01 / det, c02 / det), (c10 / det, c11 / det, c12 / det),
            (c20 / det, c21 / det, c22 / det))
