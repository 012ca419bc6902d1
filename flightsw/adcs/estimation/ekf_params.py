"""The EKF's parameters (flightsw/adcs/estimation/ekf.py): noise densities, gates, sub-stepping and
the health limits, each checked when the record is made; the equations they enter are in ekf.py's
docstring."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

# ------------------------------------------------------------------------------------ constants

#: Chi-square 99.9 % point for 2 degrees of freedom, ``-2 ln(1 - 0.999)``: a unit-vector error has
#: two degrees of freedom (Shuster & Oh 1981).  (The 3-dof point would be 16.27.)
CHI2_2DOF_999: float = -2.0 * math.log(1.0 - 0.999)


# ------------------------------------------------------------------------------------ parameters

#: Random walk densities whose zero leaves their states out of the filter.
OPTIONAL_STATES = ("torque_random_walk_nm_sqrt_s", "dipole_random_walk_am2_sqrt_s", "inertia_random_walk_sqrt_s")

@dataclass(frozen=True)
class EkfParams:
    """Estimator parameters (SI units).  Every field is validated; a bad value raises ValueError
    naming the field.

    rate_random_walk_rad_s_sqrt_s
        Rate random walk density ``sigma_w`` (rad/s/sqrt(s)): unmodelled torque over inertia.
        Default 1e-5: about 3e-6 N m of unmodelled torque (gravity gradient peak 2.8e-7 N m,
        aerodynamic, solar pressure, residual dipole, torquer error) on the smallest axis
        (0.30 kg m^2) over one 1 s step.
    attitude_noise_rad_sqrt_s
        Attitude noise density ``sigma_a`` (rad/sqrt(s)).  Default 1e-6 (0.2 arcsec over 1 s).
    initial_sigma_attitude_rad, initial_sigma_rate_rad_s
        Per-axis 1-sigma used by ``initialise`` when no ``P0`` is given.  Defaults 20 deg and
        1 deg/s (a start from a coarse attitude after detumbling).
    measurement_sigma_floor_rad
        Smallest vector sigma used (regularises ``R``).  Default 1e-6 rad.
    gate_chi2
        Per-vector innovation gate on the 2-dof NIS; ``math.inf`` disables gating.  Default 13.82.
    max_iterations, iteration_threshold_rad
        Iterated update: at most this many linearisations; re-linearise while the attitude
        correction moved by more than the threshold.  Defaults 5 and 1e-3 rad (the linearisation
        error left is then below ``1e-3^2`` rad, far below the star tracker's 3.5e-4 rad).
    max_substep_s, max_substep_rotation_rad, max_substeps
        Propagation sub-step limits (time and rotation angle) and the cap on sub-steps per call
        (bounded work per tick).  Defaults 1.0 s, 0.1 rad, 50.
    covariance_eigen_floor
        Floor of the eigenvalues of ``P`` (mixed units, taken as numbers).  Default 1e-18.
    nis_window, nis_min_samples, nis_mean_max
        NIS health: window length in vectors, samples needed before it is judged, and the bound on
        the mean per-vector NIS (expected 2).  Defaults 60, 10, 4.0 (the 99.9 % point of the mean of
        60 consistent vectors is about 2.9; the margin covers non-Gaussian sensor errors).
    max_sigma_attitude_rad, max_sigma_rate_rad_s
        Health bounds on ``sqrt(trace)`` of the attitude and rate blocks.  Defaults 1.0 rad and
        0.1 rad/s (the default initial covariance, 35 deg and 1.7 deg/s RSS, is within them).
    torque_random_walk_nm_sqrt_s, initial_sigma_torque_nm
        Torque states (module docstring): their random walk density (N m/sqrt(s); 0, the default,
        leaves them out) and initial per-axis sigma (default 1e-6 N m: a 0.05 A m^2 dipole in 20 uT).
    dipole_random_walk_am2_sqrt_s, initial_sigma_dipole_am2
        Residual dipole states (module docstring): random walk density (A m^2/sqrt(s); 0, the
        default, leaves them out) and initial per-axis sigma (default 0.05 A m^2, about 2.5 mA m^2
        per kg for 20 kg, above the 1 mA m^2/kg a magnetically clean small satellite is built to).
    inertia_random_walk_sqrt_s, initial_sigma_inertia
        Inertia states (module docstring): random walk density of the relative moment errors
        (1/sqrt(s); 0, the default, leaves them out) and their initial per-axis sigma (default 0.05:
        a 20 kg satellite's mass model from CAD and a measured mass, about 3 % 1 sigma, with margin).
    """

    rate_random_walk_rad_s_sqrt_s: float = 1e-5
    attitude_noise_rad_sqrt_s: float = 1e-6
    initial_sigma_attitude_rad: float = math.radians(20.0)
    initial_sigma_rate_rad_s: float = math.radians(1.0)
    measurement_sigma_floor_rad: float = 1e-6
    gate_chi2: float = CHI2_2DOF_999
    max_iterations: int = 5
    iteration_threshold_rad: float = 1e-3
    max_substep_s: float = 1.0
    max_substep_rotation_rad: float = 0.1
    max_substeps: int = 50
    covariance_eigen_floor: float = 1e-18
    nis_window: int = 60
    nis_min_samples: int = 10
    nis_mean_max: float = 4.0
    max_sigma_attitude_rad: float = 1.0
    max_sigma_rate_rad_s: float = 0.1
    torque_random_walk_nm_sqrt_s: float = 0.0
    initial_sigma_torque_nm: float = 1e-6
    dipole_random_walk_am2_sqrt_s: float = 0.0
    initial_sigma_dipole_am2: float = 0.05
    inertia_random_walk_sqrt_s: float = 0.0
    initial_sigma_inertia: float = 0.05

    def __post_init__(self) -> None:
        ints = {"max_iterations", "max_substeps", "nis_window", "nis_min_samples"}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ints:
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                    raise ValueError(f"EkfParams.{f.name} must be an integer >= 1, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"EkfParams.{f.name} must be a number, got {v!r}")
            ok = (v > 0.0 or (f.name in OPTIONAL_STATES and v == 0.0)) and \
                (math.isfinite(v) or (f.name == "gate_chi2" and v == math.inf))
            if not ok:
                raise ValueError(f"EkfParams.{f.name} must be a positive finite number, got {v!r}")
        if self.nis_min_samples > self.nis_window:
            raise ValueError(f"EkfParams.nis_min_samples ({self.nis_min_samples}) must not exceed "
                             f"nis_window ({self.nis_window})")
