"""Fine sun sensor emulator (CubeSense class) on the -Y facet, and CAN node FSS.

Model (thesis Sec. 4.4.2, docs/reference.md "Sensors").  s = A s_eci is the true unit Sun vector in
body axes, b = [0, -1, 0] the boresight, beta = acos(b . s) the incidence angle::

    sigma(beta) = 0.1 deg (beta <= 40), 0.3 deg (beta <= 60), 0.5 deg (beta <= 90); invalid past 90
    (e1, e2) ~ N(0, sigma^2) each, along two unit axes u1, u2 transverse to s (radians)
    theta = |(e1, e2)|,  d = (e1 u1 + e2 u2) / theta
    s_meas = cos(theta) s + sin(theta) d          (s rotated by theta towards d, still a unit vector)
    raw    = round(30000 s_meas)  per component   (FSS_DATA SX, SY, SZ; LSB 1/30000)

So the error is Gaussian with the band's sigma on each transverse axis and the total angular error
theta is Rayleigh distributed (mean sigma sqrt(pi/2), RMS sigma sqrt(2), 99.73 % below 3.44 sigma).
The sensor reports in body axes (its mounting is calibrated, CM_ of FSS_DATA).

Validity: VALID = 0 with a zero vector when beta > 90 deg (180 deg FOV, half sphere) or when the
sunlit fraction f is below ``min_sunlit_fraction`` (or is 0).  Default 0.5 (assumed): half the
Sun's disc, the same boundary as the world's eclipse flag (plant/world/environment.py).  In deeper
penumbra a real sensor sees a crescent whose centroid is off the Sun's centre by up to its 0.27 deg
radius, comparable to the noise; rather than model that shift we declare such samples invalid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.devices.checks import finite
from plant.devices.sampled_sensor import SampledSensorNode

# Boresight, body frame: the -Y facet (thesis Sec. 4.4.2, seed).
BORESIGHT_SBC = (0.0, -1.0, 0.0)
# (largest incidence of the band in deg, 1-sigma noise in deg): thesis Sec. 4.4.2 (seed).  The
# last edge is the FOV half angle (180 deg FOV, seed).
NOISE_BANDS_DEG = ((40.0, 0.1), (60.0, 0.3), (90.0, 0.5))
# Sunlit fraction below which the sensor gives no output (assumed; see module docstring).
MIN_SUNLIT_FRACTION = 0.5
# FSS_DATA components: 16-bit signed, raw = round(30000 x), range [-1, 1] (bus/adcs.dbc, BO_ 819).
RAW_PER_UNIT = 30000

_RAD = math.pi / 180.0



@dataclass(frozen=True)
class FssParams:
    """Fine sun sensor parameters; checked on construction.

    ``noise_bands_deg``: ((max incidence deg, sigma deg), ...) with increasing edges in (0, 90];
    the last edge is the FOV half angle.  ``min_sunlit_fraction`` in [0, 1].
    """
    noise_bands_deg: tuple[tuple[float, float], ...] = NOISE_BANDS_DEG      # seed
    min_sunlit_fraction: float = MIN_SUNLIT_FRACTION                       # assumed

    def __post_init__(self) -> None:
        bands = self.noise_bands_deg
        if not isinstance(bands, (tuple, list)) or not bands:
            raise ValueError(f"noise_bands_deg: {bands!r} must be a non-empty sequence of (edge_deg, sigma_deg)")
        clean, previous = [], 0.0
        for i, band in enumerate(bands):
            if not isinstance(band, (tuple, list)) or len(band) != 2:
                raise ValueError(f"noise_bands_deg[{i}]: {band!r} must be a pair (edge_deg, sigma_deg)")
            edge = finite(f"noise_bands_deg[{i}] edge", band[0], 0.0, 90.0)
            if edge <= previous:
                raise ValueError(f"noise_bands_deg[{i}] edge: {edge} must exceed the previous edge {previous}")
            sigma = finite(f"noise_bands_deg[{i}] sigma", band[1], 0.0, 10.0)
            clean.append((edge, sigma))
            previous = edge
        object.__setattr__(self, "noise_bands_deg", tuple(clean))
        finite("min_sunlit_fraction", self.min_sunlit_fraction, 0.0, 1.0)

    @property
    def fov_half_angle_deg(self) -> float:
        return self.noise_bands_deg[-1][0]


def incidence_deg(sun_sbc) -> float:
    """Angle between the boresight [0, -1, 0] and the (unit) body Sun vector, deg."""
    c = -float(sun_sbc[1]) / math.sqrt(float(sun_sbc[0]) ** 2 + float(sun_sbc[1]) ** 2 + float(sun_sbc[2]) ** 2)
    return math.degrees(math.acos(-1.0 if c < -1.0 else 1.0 if c > 1.0 else c))


def noise_sigma_deg(params: FssParams, beta_deg: float) -> float | None:
    """The band's 1-sigma noise for incidence ``beta_deg``, or None past the FOV."""
    for edge, sigma in params.noise_bands_deg:
        if beta_deg <= edge:
            return sigma
    return None


def measure_sun_sbc(params: FssParams, sun_sbc, sunlit_fraction: float,
                    rng: np.random.Generator) -> np.ndarray | None:
    """Measured unit Sun vector (body, not quantised), or None when invalid (FOV, eclipse).

    Draws exactly 2 normals per call, valid or not.
    """
    n1, n2 = rng.standard_normal(2)
    if sunlit_fraction <= 0.0 or sunlit_fraction < params.min_sunlit_fraction:
        return None
    x, y, z = float(sun_sbc[0]), float(sun_sbc[1]), float(sun_sbc[2])
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    c = -y
    sigma = noise_sigma_deg(params, math.degrees(math.acos(-1.0 if c < -1.0 else 1.0 if c > 1.0 else c)))
    if sigma is None:
        return None
    # u1 = normalise(e_k x s) with e_k the body axis least aligned with s; u2 = s x u1
    ax, ay, az = abs(x), abs(y), abs(z)
    if ax <= ay and ax <= az:
        u1 = (0.0, -z, y)
    elif ay <= az:
        u1 = (z, 0.0, -x)
    else:
        u1 = (-y, x, 0.0)
    k = 1.0 / math.sqrt(u1[0] ** 2 + u1[1] ** 2 + u1[2] ** 2)
    u1x, u1y, u1z = u1[0] * k, u1[1] * k, u1[2] * k
    u2x, u2y, u2z = y * u1z - z * u1y, z * u1x - x * u1z, x * u1y - y * u1x
    e1, e2 = sigma * _RAD * float(n1), sigma * _RAD * float(n2)
    theta = math.hypot(e1, e2)
    if theta == 0.0:
        return np.array([x, y, z])
    ct, st = math.cos(theta), math.sin(theta) / theta
    return np.array([ct * x + st * (e1 * u1x + e2 * u2x),
                     ct * y + st * (e1 * u1y + e2 * u2y),
                     ct * z + st * (e1 * u1z + e2 * u2z)])


def sun_to_raw(sun_sbc) -> tuple[int, int, int]:
    """FSS_DATA raw: round(30000 x) per component, saturated to [-30000, 30000]."""
    out = []
    for v in sun_sbc:
        r = round(float(v) * RAW_PER_UNIT)
        out.append(-RAW_PER_UNIT if r < -RAW_PER_UNIT else RAW_PER_UNIT if r > RAW_PER_UNIT else r)
    return out[0], out[1], out[2]




class FssNode(SampledSensorNode):
    """CAN node FSS: FSS_DATA on ticks with ``tick % period_ticks == phase_ticks``, HB_FSS each second
    (plant/devices/sampled_sensor.py).

    Reads ``truth.world.sun_eci``, ``truth.world.sunlit_fraction`` and ``truth.dcm_bi``.  With no
    world state yet it sends a zero vector with VALID = 0.
    """

    name = "FSS"
    data_frames = ("FSS_DATA",)
    payload = ("SX", "SY", "SZ", "VALID")
    params_cls = FssParams
    last_sun_sbc: np.ndarray | None = None      # last valid-or-None measurement before quantisation

    def check_frame(self, spec) -> None:
        for s in spec.signals:
            if s.name in ("SX", "SY", "SZ") and (s.raw_min, s.raw_max) != (-RAW_PER_UNIT, RAW_PER_UNIT):
                raise ValueError(f"FSS_DATA.{s.name}: raw range [{s.raw_min}, {s.raw_max}] in the DBC; this "
                                 f"emulator expects [{-RAW_PER_UNIT}, {RAW_PER_UNIT}] (LSB 1/{RAW_PER_UNIT})")

    def measure(self) -> tuple[tuple[int, int, int, int]]:
        truth = self.truth
        world = truth.world
        if world is None:
            self.rng.standard_normal(2)              # keep the draw count per sample constant
            s = None
        else:
            s = measure_sun_sbc(self.params, truth.dcm_bi @ world.sun_eci, float(world.sunlit_fraction), self.rng)
        self.last_sun_sbc = s
        return ((0, 0, 0, 0) if s is None else (*sun_to_raw(s), 1),)
