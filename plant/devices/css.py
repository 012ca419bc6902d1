"""Coarse sun sensor emulator: six photodiodes, one per facet, and CAN node CSS.

Model (thesis Sec. 4.4.2, docs/reference.md "Sensors"), facet normals n_i = +X, -X, +Y, -Y, +Z, -Z
(body), s = A s_eci the unit Sun vector in body axes, f the sunlit fraction (0 umbra .. 1)::

    I_i   = clip(max(0, n_i . s) f + a_i + e_i, 0, 1),    e_i ~ N(0, sigma^2)
    raw_i = round(255 I_i)                                 (CSS_DATA, 8 bits, full scale = 1 AU normal)

The cosine response is the photodiode's; in penumbra every reading scales with f.  "Sunlit part of
the orbit only" (seed): with f = 0 the readings are 0 and VALID = 0; otherwise VALID = 1.

Albedo ``a_i`` (off by default, assumed model): a_i = rho max(0, n_i . nadir) max(0, r_hat . s_eci),
rho = 0.3 (Earth's mean albedo), i.e. a diffuse Earth seen only by facets facing nadir, lit like
the sub-satellite point.  It ignores the Earth disc's finite size (68 deg half angle at 500 km, so
facets tilted past 90 deg from nadir also see a sliver) and the spread of reflected light.

Noise default (derived).  The flight software's standard reconstruction is
``s_hat = normalise([I_PX - I_MX, I_PY - I_MY, I_PZ - I_MZ])``; the seed asks for a maximum
error of 9 deg.  As for the magnetometer (0.5 uT sigma, "maximum" 1.5 uT = 3 sigma), "maximum" is
taken as the 3-sigma probability: the 99.73rd percentile of the angle between s_hat and s over
attitudes drawn uniformly (Sun direction uniform on the body sphere), full Sun, no albedo.
First-order estimate: a lit and a dark diode per axis, the dark one clipped at 0, give per-axis
variance sigma^2 (1 + 1/2 - 1/(2 pi)) = 1.34 sigma^2; the transverse error is then Rayleigh, whose
99.73rd percentile is 3.44 sqrt(1.34) sigma = 3.98 sigma, so sigma = 0.157 rad / 3.98 = 0.039.  The
dark diodes' clipping also biases each difference by -0.4 sigma sign(s_k), which tilts s_hat off
the octant diagonals and fattens the tail: a Monte Carlo (4e5 attitudes, with the 8-bit
quantisation) gives 9.0 deg at sigma = 0.036, the default (7.5 deg at 0.030, 10.0 deg at 0.040).
The single worst attitude (near a face normal with small transverse components) reaches about
9.6 deg; along a face normal it is 7.3 deg.  tests/plant/devices/test_css.py measures it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant.devices.checks import finite
from plant.devices.sampled_sensor import SampledSensorNode

# Facet normals, body frame, in CSS_DATA order (bus/adcs.dbc BO_ 818 comment; seed: one diode per facet).
FACET_NORMALS_SBC = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                              [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
FACET_NORMALS_SBC.flags.writeable = False
# Per-diode noise, fraction of full scale (derived above from the seed's 9 deg maximum error).
NOISE_SIGMA = 0.036
# Earth's mean Bond albedo, for the optional albedo term (assumed, textbook value).
ALBEDO_FRACTION = 0.3
# CSS_DATA readings: 8 bits unsigned, 1/255 of full scale (bus/adcs.dbc, BO_ 818).
FULL_SCALE_COUNTS = 255

_READING_NAMES = ("I_PX", "I_MX", "I_PY", "I_MY", "I_PZ", "I_MZ")



@dataclass(frozen=True)
class CssParams:
    """Coarse sun sensor parameters; checked on construction."""
    noise_sigma: float = NOISE_SIGMA              # derived (module docstring), fraction of full scale
    albedo_enabled: bool = False                  # assumed off: the seed models no albedo
    albedo_fraction: float = ALBEDO_FRACTION      # assumed

    def __post_init__(self) -> None:
        finite("noise_sigma", self.noise_sigma, 0.0, 1.0)
        if not isinstance(self.albedo_enabled, (bool, np.bool_)):
            raise ValueError(f"albedo_enabled: {self.albedo_enabled!r} must be True or False")
        finite("albedo_fraction", self.albedo_fraction, 0.0, 1.0)


def measure_readings(params: CssParams, sun_sbc, sunlit_fraction: float, rng: np.random.Generator,
                     nadir_sbc=None, subsatellite_sun_cos: float = 0.0) -> np.ndarray:
    """Six readings (+X, -X, +Y, -Y, +Z, -Z), fractions of full scale in [0, 1], not quantised.

    ``sun_sbc``: unit Sun vector, body; ``sunlit_fraction`` in [0, 1]; ``nadir_sbc`` (unit, body) and
    ``subsatellite_sun_cos`` (r_hat . s_eci) feed the albedo term when ``params.albedo_enabled``.
    All zeros when ``sunlit_fraction <= 0``.  Draws exactly 6 normals per call, lit or not.
    """
    noise = rng.standard_normal(6)
    if sunlit_fraction <= 0.0:
        return np.zeros(6)
    light = FACET_NORMALS_SBC @ np.asarray(sun_sbc, dtype=float)
    signal = np.maximum(light, 0.0) * sunlit_fraction
    if params.albedo_enabled and nadir_sbc is not None and subsatellite_sun_cos > 0.0:
        view = np.maximum(FACET_NORMALS_SBC @ np.asarray(nadir_sbc, dtype=float), 0.0)
        signal += params.albedo_fraction * subsatellite_sun_cos * view
    return np.clip(signal + params.noise_sigma * noise, 0.0, 1.0)


def readings_to_raw(readings) -> tuple[int, ...]:
    """CSS_DATA raw counts: round(255 I), saturated to [0, 255]."""
    out = []
    for x in readings:
        r = round(float(x) * FULL_SCALE_COUNTS)
        out.append(0 if r < 0 else FULL_SCALE_COUNTS if r > FULL_SCALE_COUNTS else r)
    return tuple(out)




class CssNode(SampledSensorNode):
    """CAN node CSS: CSS_DATA on ticks with ``tick % period_ticks == phase_ticks``, HB_CSS each second
    (plant/devices/sampled_sensor.py).

    Reads ``truth.world.sun_eci``, ``sunlit_fraction``, ``r_eci_m`` (albedo only) and ``truth.dcm_bi``.
    With no world state yet it sends zeros with VALID = 0.
    """

    name = "CSS"
    data_frames = ("CSS_DATA",)
    payload = (*_READING_NAMES, "VALID")
    params_cls = CssParams
    last_readings: np.ndarray | None = None     # last readings before quantisation

    def check_frame(self, spec) -> None:
        for s in spec.signals:
            if s.name in _READING_NAMES and (s.raw_min, s.raw_max, s.length) != (0, FULL_SCALE_COUNTS, 8):
                raise ValueError(f"CSS_DATA.{s.name}: raw range [{s.raw_min}, {s.raw_max}] ({s.length} bits) "
                                 f"in the DBC; this emulator expects [0, {FULL_SCALE_COUNTS}] in 8 bits")

    def measure(self) -> tuple[tuple[int, ...]]:
        truth = self.truth
        world = truth.world
        if world is None:
            self.rng.standard_normal(6)              # keep the draw count per sample constant
            self.last_readings = None
            return ((0, 0, 0, 0, 0, 0, 0),)
        dcm = truth.dcm_bi
        f = float(world.sunlit_fraction)
        nadir, cos_sub = None, 0.0
        if self.params.albedo_enabled:
            r = np.asarray(world.r_eci_m, dtype=float)
            r_hat = r / np.linalg.norm(r)
            nadir = -(dcm @ r_hat)
            cos_sub = float(r_hat @ world.sun_eci)
        readings = measure_readings(self.params, dcm @ world.sun_eci, f, self.rng, nadir, cos_sub)
        self.last_readings = readings
        return ((*readings_to_raw(readings), 1 if f > 0.0 else 0),)
