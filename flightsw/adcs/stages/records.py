"""What the ADCS stages hand each other: one frozen record per hand-over (flightsw/adcs/stages/).

    CycleInputs     inputs stage -> estimation, FDIR and mode, magnetic control, telemetry (1 Hz)
    ModeDecision    FDIR and mode stage -> magnetic control, the actuator owners, telemetry (1 Hz)
    ControlOutput   attitude control -> the wheel command owner, telemetry (10 Hz, or 1 Hz with CTRL_FAST 0)

A record is built once and read by the later stages; none of them writes back into it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flightsw.adcs.control.attitude_control import AttitudeCommand
from flightsw.adcs.control.reference import Reference
from flightsw.adcs.estimation.measurement_model import VectorMeasurement


@dataclass(frozen=True, slots=True)
class CycleInputs:
    """What one estimator cycle reads from the drivers (stage 1), all at its release tick."""
    tick: int
    t: float
    orbit: object                       # flightsw/adcs/onboard/orbit.py OrbitState
    w_speed: np.ndarray                 # measured wheel speeds, rad/s
    rpm: dict[str, float]
    h_w: np.ndarray                     # wheel momentum, N m s, body axes
    meas: list[tuple[int, list[VectorMeasurement]]]
    silent: set[str]
    friction: dict[str, float]
    frozen: set[str]
    sensor_ok: dict[str, bool]
    open_coils: object
    fss_valid: bool
    mag: object                         # the latest coil-free magnetometer sample, or None
    wheels_reporting: bool


@dataclass(frozen=True, slots=True)
class ModeDecision:
    """Stage 3's output: the mode of this cycle and the estimate it was decided on."""
    mode: str
    q_est: np.ndarray | None
    w_est: np.ndarray | None
    rate_bo: float | None
    dump_requested: bool
    entered_safe: bool = False          # this cycle's decision went to SAFE


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One attitude control step: the reference it flew and the controller's command."""
    target: Reference
    command: AttitudeCommand
