"""Three-axis magnetometer emulator: measurement model and CAN node MAG.

Model (thesis eq. 4.4.1, docs/reference.md "Sensors"), per body axis, in nT::

    b_meas = A b_eci + bias + k_leak m_coil + n,     n ~ N(0, sigma^2),  sigma = 500 nT
    raw    = clamp(round(b_meas / 5 nT), -32768, 32767)                  (MAG_DATA, 5 nT LSB)

``A`` is the inertial-to-body DCM of the truth (``dcm_bi``); the seed's 0.5 uT per axis gives a
3-sigma ("maximum") error of 1.5 uT.  ``m_coil`` is the torquer dipole that is on at the sample
time (``Truth.coil_dipole_sbc_am2``, A m^2): a coil switched on during the measurement leaks into
the reading (the seed keeps 20 % of each magnetic period coil-free for this reason).  The leakage
is one scalar gain per axis (a diagonal coupling); a real geometry couples axes, which a later
3x3 matrix could model.  Bias is a constant (0 by default, seed: bias drift left out) for fault
campaigns.  The magnetometer works at any attitude, so VALID is 1 whenever there is a world
state to sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.devices.checks import finite
from plant.devices.sampled_sensor import SampledSensorNode

# Noise 0.5 uT (1-sigma) per axis: thesis Sec. 4.4.1 (seed).
NOISE_SIGMA_NT = 500.0
# Coil-to-sensor leakage, nT per A m^2 of coil dipole (assumed).  The far field of a dipole m on
# its equator is B = (mu0 / 4 pi) m / r^3 = 1e-7 m / r^3 T, so 2000 nT per A m^2 is a coil about
# 0.37 m from the sensor (0.46 m on the coil axis), i.e. across a 0.3 x 0.3 x 0.4 m body.  A coil
# within 10 cm would give about 100 uT per A m^2; that is why measurements avoid coil on-time.
LEAKAGE_NT_PER_AM2 = 2000.0
# MAG_DATA field: 16-bit signed, 5 nT LSB (bus/adcs.dbc, BO_ 817).
LSB_NT = 5.0
RAW_MIN, RAW_MAX = -32768, 32767




@dataclass(frozen=True)
class MagnetometerParams:
    """Magnetometer parameters (SI-ish units in the names); checked on construction."""
    noise_sigma_nt: float = NOISE_SIGMA_NT                  # seed
    leakage_nt_per_am2: float = LEAKAGE_NT_PER_AM2          # assumed, see LEAKAGE_NT_PER_AM2
    bias_sbc_nt: tuple[float, float, float] = (0.0, 0.0, 0.0)   # assumed 0 (seed: no bias modelled)

    def __post_init__(self) -> None:
        finite("noise_sigma_nt", self.noise_sigma_nt, 0.0)
        finite("leakage_nt_per_am2", self.leakage_nt_per_am2)     # sign follows the geometry
        bias = self.bias_sbc_nt
        if not isinstance(bias, (tuple, list, np.ndarray)) or len(bias) != 3:
            raise ValueError(f"bias_sbc_nt: {bias!r} must be three numbers (nT)")
        for i, b in enumerate(bias):
            finite(f"bias_sbc_nt[{i}]", b)
        object.__setattr__(self, "bias_sbc_nt", tuple(float(b) for b in bias))


def measure_field_sbc_nt(params: MagnetometerParams, b_sbc_nt, coil_dipole_sbc_am2,
                         rng: np.random.Generator) -> np.ndarray:
    """Measured field (nT, body axes, not quantised) from the true body field ``b_sbc_nt`` (nT).

    ``b + bias + leakage * coil_dipole + N(0, sigma^2)`` per axis; draws exactly 3 normals.
    """
    noise = rng.standard_normal(3)
    p = params
    return (np.asarray(b_sbc_nt, dtype=float) + p.bias_sbc_nt
            + p.leakage_nt_per_am2 * np.asarray(coil_dipole_sbc_am2, dtype=float)
            + p.noise_sigma_nt * noise)


def field_to_raw(b_nt) -> tuple[int, int, int]:
    """MAG_DATA raw counts: round to the 5 nT LSB, saturate at the 16-bit range (no wrap)."""
    out = []
    for x in b_nt:
        r = round(float(x) / LSB_NT)
        out.append(RAW_MIN if r < RAW_MIN else RAW_MAX if r > RAW_MAX else r)
    return out[0], out[1], out[2]




def _check_frame(spec, lsb: float, raw_range: tuple[int, int], names: tuple[str, ...]) -> None:
    for s in spec.signals:
        if s.name in names and (not math.isclose(s.scale, lsb, rel_tol=1e-12)
                                or (s.raw_min, s.raw_max) != raw_range):
            raise ValueError(f"{spec.name}.{s.name}: scale {s.scale}, raw range [{s.raw_min}, {s.raw_max}] "
                             f"in the DBC; this emulator expects {lsb} and {list(raw_range)}")


class MagnetometerNode(SampledSensorNode):
    """CAN node MAG: MAG_DATA on ticks with ``tick % period_ticks == phase_ticks``, HB_MAG each second
    (plant/devices/sampled_sensor.py).

    Reads ``truth.world.b_eci_nt``, ``truth.dcm_bi`` and ``truth.coil_dipole_sbc_am2``.  With no
    world state yet (``truth.world is None``) it sends a zero field with VALID = 0.
    """

    name = "MAG"
    data_frames = ("MAG_DATA",)
    payload = ("BX", "BY", "BZ", "VALID")
    params_cls = MagnetometerParams
    last_b_sbc_nt: np.ndarray | None = None     # last measured field before quantisation

    def check_frame(self, spec) -> None:
        _check_frame(spec, LSB_NT, (RAW_MIN, RAW_MAX), ("BX", "BY", "BZ"))

    def measure(self) -> tuple[tuple[int, int, int, int]]:
        truth = self.truth
        world = truth.world
        if world is None:
            self.rng.standard_normal(3)              # keep the draw count per sample constant
            self.last_b_sbc_nt = None
            return ((0, 0, 0, 0),)
        b = measure_field_sbc_nt(self.params, truth.dcm_bi @ world.b_eci_nt, truth.coil_dipole_sbc_am2, self.rng)
        self.last_b_sbc_nt = b
        return ((*field_to_raw(b), 1),)
