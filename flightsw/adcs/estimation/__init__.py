"""Onboard attitude determination: static solutions (TRIAD, Davenport q-method) and the gyro-less
multiplicative EKF.  Pure algorithms on numpy arrays; no bus, no plant."""
from flightsw.adcs.estimation.covariance import transition_matrix
from flightsw.adcs.estimation.ekf import Ekf
from flightsw.adcs.estimation.ekf_params import CHI2_2DOF_999, EkfParams
from flightsw.adcs.estimation.error_dynamics import error_dynamics_matrix
from flightsw.adcs.estimation.measurement_model import (
    MeasurementResult,
    VectorMeasurement,
    apply_error,
    attitude_error_rad,
    attitude_jacobians,
    tangent_innovation,
    vector_measurement_jacobian,
)
from flightsw.adcs.estimation.static_attitude import (
    MIN_SEPARATION_RAD,
    AttitudeSolution,
    q_method,
    triad,
    triad_covariance,
)

__all__ = [
    "AttitudeSolution", "CHI2_2DOF_999", "Ekf", "EkfParams", "MIN_SEPARATION_RAD", "MeasurementResult",
    "VectorMeasurement", "apply_error", "attitude_error_rad", "attitude_jacobians",
    "error_dynamics_matrix", "q_method", "tangent_innovation", "transition_matrix", "triad",
    "triad_covariance", "vector_measurement_jacobian",
]
