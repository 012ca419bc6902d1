"""Cross-product magnetic momentum dumping of the reaction wheels (docs/reference.md "Algorithms").

Law (the standard cross-product law, e.g. Sidi, "Spacecraft Dynamics and Control", 1997, Ch. 7;
Camillo & Markley 1980)::

    h_err = h_wheels - h_target                      (body frame, N m s)
    m     = K (h_err x B) / |B|^2                    (A m^2; K in 1/s)
    tau   = m x B = K ((h_err . b) b - h_err) = -K h_err_perp      (N m, on the body)

``h_err_perp`` is the part of ``h_err`` normal to the field; the part along B cannot be touched by a
magnetic torque at this instant (it can later, as the field turns along the orbit).  Sign: the
attitude controller holds the body rate, so the wheels absorb the magnetic torque,
``dh_wheels/dt = tau``, and ``h_err`` decays at rate ``K`` in the plane normal to B.

Gain: K = 1e-3 1/s [assumed]: a 1000 s time constant for the momentum normal to B, so a momentum of
1 to 2 mNms (a little more than an orbit of the 2.8e-7 Nm peak gravity gradient torque, which
the wheels must store between eclipses) asks for about 0.05 A m^2 in a 30 uT field, and the 36.9 mNms worst case 1.2 A m^2:
inside the 1.6 A m^2 effective limit of the torquers (flightsw.mtq.on_time, which scales larger
commands down keeping the direction).  The seed dumps in eclipse only (docs/reference.md, "Magnetic
torquers"): ``eclipse_only`` is a parameter the *caller* (mode logic) applies with
:func:`dump_allowed`; this law itself never looks at the sun.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from flightsw.checks import check_positive, check_vector3


@dataclass(frozen=True)
class MomentumDumpParams:
    """``gain_per_s`` K [assumed, 1e-3 1/s]; ``h_target_sbc_nms`` wheel momentum to dump towards, body
    frame [assumed, zero]; ``eclipse_only`` dump in eclipse only [seed]; ``min_field_t`` no command
    below this |B| [assumed, 1 uT]."""

    gain_per_s: float = 1e-3
    h_target_sbc_nms: tuple[float, float, float] = (0.0, 0.0, 0.0)
    eclipse_only: bool = True
    min_field_t: float = 1e-6

    def __post_init__(self) -> None:
        check_positive("gain_per_s", self.gain_per_s, allow_zero=True)
        check_vector3("h_target_sbc_nms", self.h_target_sbc_nms)
        if not isinstance(self.eclipse_only, bool):
            raise ValueError(f"eclipse_only: expected a bool, got {self.eclipse_only!r}")
        check_positive("min_field_t", self.min_field_t)


def dump_allowed(params: MomentumDumpParams, in_eclipse: bool) -> bool:
    """Whether the caller may dump now: always unless ``eclipse_only``, then only in eclipse."""
    return (not params.eclipse_only) or bool(in_eclipse)


def dump_dipole(h_wheels_sbc_nms: Sequence[float], b_sbc_t: Sequence[float],
                params: MomentumDumpParams = MomentumDumpParams()) -> np.ndarray:
    """``m = K (h_err x B) / |B|^2`` (A m^2, body frame); zero if |B| < ``min_field_t``."""
    h = check_vector3("h_wheels_sbc_nms", h_wheels_sbc_nms)
    b = check_vector3("b_sbc_t", b_sbc_t)
    b2 = float(b @ b)
    if b2 < params.min_field_t ** 2:
        return np.zeros(3)
    h_err = h - np.asarray(params.h_target_sbc_nms, dtype=float)
    return params.gain_per_s * np.cross(h_err, b) / b2


def dump_torque(dipole_sbc_am2: Sequence[float], b_sbc_t: Sequence[float]) -> np.ndarray:
    """Magnetic torque on the body, ``m x B`` (N m, body frame)."""
    return np.cross(check_vector3("dipole_sbc_am2", dipole_sbc_am2), check_vector3("b_sbc_t", b_sbc_t))
