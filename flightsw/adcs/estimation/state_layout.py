"""Where the estimator's optional error-state blocks sit (flightsw/adcs/estimation/ekf.py).

After the attitude and rate errors (states 0-5) come, each when its random walk density is positive,
three torque states (N m), three residual-dipole states (A m^2) and three inertia states (the
principal moments' relative errors), in that order: the error state has 6 to 15 elements.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from flightsw.adcs.estimation.ekf_params import EkfParams

#: Largest relative error of a principal moment the inertia states may reach: for a diagonal ``J``
#: the flown ``J + diag(J_ii e_i)`` stays positive definite.
MAX_INERTIA_ERROR = 0.5


@dataclass(frozen=True)
class StateLayout:
    """Which optional blocks the filter has and where they start; ``size`` the error state's length."""

    torque: bool
    dipole: bool
    inertia: bool
    dipole_start: int           # first dipole state (when there are any)
    inertia_start: int          # first inertia state (when there are any)
    size: int

    @classmethod
    def of(cls, p: EkfParams) -> StateLayout:
        torque = p.torque_random_walk_nm_sqrt_s > 0.0
        dipole = p.dipole_random_walk_am2_sqrt_s > 0.0
        inertia = p.inertia_random_walk_sqrt_s > 0.0
        dipole_start = 6 + 3 * torque
        inertia_start = dipole_start + 3 * dipole
        return cls(torque, dipole, inertia, dipole_start, inertia_start, inertia_start + 3 * inertia)

    def random_walks(self, p: EkfParams) -> list[tuple[int, float]]:
        """``(first state, random walk density)`` of each optional block present."""
        blocks = ((self.torque, 6, p.torque_random_walk_nm_sqrt_s),
                  (self.dipole, self.dipole_start, p.dipole_random_walk_am2_sqrt_s),
                  (self.inertia, self.inertia_start, p.inertia_random_walk_sqrt_s))
        return [(start, density) for present, start, density in blocks if present]

    def full_covariance(self, P0: np.ndarray | None, p: EkfParams) -> np.ndarray:  # noqa: N803
        """``P0`` as given (unchecked), or the diagonal of the params' initial sigmas; a 6x6 one gets
        the optional blocks' initial per-axis sigmas on the diagonal."""
        if P0 is None:
            P0 = np.diag([p.initial_sigma_attitude_rad ** 2] * 3 + [p.initial_sigma_rate_rad_s ** 2] * 3)
        if self.size > 6 and np.shape(P0) == (6, 6):
            extra = [p.initial_sigma_torque_nm ** 2] * 3 * self.torque \
                + [p.initial_sigma_dipole_am2 ** 2] * 3 * self.dipole \
                + [p.initial_sigma_inertia ** 2] * 3 * self.inertia
            P0 = np.block([[np.asarray(P0, dtype=float), np.zeros((6, len(extra)))],
                           [np.zeros((len(extra), 6)), np.diag(extra)]])
        return P0

    def corrected(self, torque_nm: np.ndarray, dipole_am2: np.ndarray, inertia_error: np.ndarray,
                  dx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The torque, dipole and inertia-error estimates with the error-state correction ``dx``
        added to those present; the inertia errors clamped to +-``MAX_INERTIA_ERROR``."""
        if self.torque:
            torque_nm = torque_nm + dx[6:9]
        if self.dipole:
            dipole_am2 = dipole_am2 + dx[self.dipole_start:self.dipole_start + 3]
        if self.inertia:
            inertia_error = np.clip(inertia_error + dx[self.inertia_start:], -MAX_INERTIA_ERROR, MAX_INERTIA_ERROR)
        return torque_nm, dipole_am2, inertia_error
