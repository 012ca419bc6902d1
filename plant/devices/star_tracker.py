"""Star tracker emulator (CubeStar class): three star centroids per sample, CAN node STR.

Model (thesis Sec. 4.4.3, docs/reference.md "Sensors"): the tracker reports three matched stars as
centroids on its image plane; the flight software turns each centroid back into a measured unit
vector and pairs it with the catalogue direction of the same ``STAR_ID`` (bus/star_catalogue.py).

Sensor frame: built from the boresight b by the construction shared with the flight software
(bus/star_tracker_frame.py ``sensor_from_body``: Z_s = b, X_s = body X projected normal to b, Y_s =
Z_s x X_s; ``v_sensor = M_sb v_sbc``).

One sample, at the truth of its SYNC tick:
 1. Exclusions (no solution): body rate |w_bi| > ``max_rate_deg_s``; the Sun (when any of its disc is
    lit, ``sunlit_fraction > 0``) within ``fov_radius_deg + sun_margin_deg`` of the boresight; the
    Earth's disc (angular radius asin(R_E / |r|)) within ``fov_radius_deg + earth_margin_deg`` of it,
    i.e. angle(boresight, nadir) < asin(R_E/|r|) + fov + earth margin.  The Moon is not modelled.
    Without a world state (``truth.world is None``, a bench) only the rate is checked.
 2. Star choice (deterministic), ``star_choice``:
    ``brightest``: the catalogue stars within the FOV radius, in ascending id order (the catalogue's
    brightness proxy: lowest id = "brightest"), taken greedily, skipping any star closer than
    ``min_star_separation_deg`` to one already taken (a matcher avoids blended pairs), until
    ``stars_used`` are taken;
    ``spread`` (default): of the ``candidate_stars`` brightest so separated, the ``stars_used`` whose
    image-plane points have the largest spread about their own centroid, sum |p_i - p_mean|^2 (ties by
    the lower ids).  The roll about the boresight is solved from that spread (its information is
    sum |p_i - p_mean|^2 / sigma^2): 141 arcsec 1 sigma per sample against 235 for the three
    brightest (a Monte Carlo over 400 random fields, q-method solution).
 3. Projection (pinhole): v_s = M_sb A_bi s_eci, x = f v_x / v_z, y = f v_y / v_z (mm).
 4. Errors: each centroid gets independent Gaussian noise sigma_mm = f tan(across_sigma_deg) per
    image axis (eq. 4.4.2: 6.28 tan 0.02 deg = 0.0022 mm, 0.39 pixel of 5.6 um).  The error about the
    boresight (roll) is what this centroid noise yields through the three stars' geometry, 150-250
    arcsec 1 sigma for stars within the 20 deg field: the thesis gives no separate roll figure.  An
    extra common roll of the image (one Gaussian angle per sample, sigma ``roll_sigma_deg``, default 0)
    is kept for studies of a tracker with an additional roll error; a rotation of the image by +d is
    the rotation of the measured vectors by +d about +Z_s.
 5. Quantisation to the DBC LSB (STR_STAR*.X/Y: 0.1 um, raw = round(mm / LSB)), saturating at the
    field range.
The seven normals of a sample (x noise x3, y noise x3, roll) are drawn on every sample tick, valid or
not, so the random stream does not depend on the geometry.

Inverse (what a flight-software driver does with a frame, pure helpers below): x_mm = X_raw * LSB,
u_s = [x, y, f] / |[x, y, f]|, u_sbc = M_sb^T u_s; the reference is star_catalogue.direction_eci(ID).

Parameter choices (docs/reference.md tags): focal length, across-boresight sigma, pixel size, FOV radius,
boresight and three stars are [seed]; the rest are [assumed], see ``StarTrackerParams``.
"""
from __future__ import annotations

import itertools
import math
import numbers
from collections import Counter
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue, FrameSpec
from bus.checks import is_finite_real
from bus.contract import HEARTBEAT_TICKS
from bus.star_catalogue import StarCatalogue, default_star_catalogue
from bus.star_tracker_frame import NOMINAL_BORESIGHT_SBC, sensor_from_body
from plant.devices.sampled_sensor import SampledSensorNode

# WGS-84 equatorial radius (as plant/world/frames.py), for the Earth's apparent disc.
EARTH_RADIUS_M = 6378137.0
STAR_FRAMES = ("STR_STAR1", "STR_STAR2", "STR_STAR3")     # bus/adcs.dbc

STAR_CHOICES = ("spread", "brightest")
EXCLUDED_RATE, EXCLUDED_SUN, EXCLUDED_EARTH, TOO_FEW_STARS = "rate", "sun", "earth", "stars"


@dataclass(frozen=True)
class StarTrackerParams:
    """Star tracker parameters; a bad value raises ValueError naming the field.

    [seed]    focal_length_mm 6.28, across_sigma_deg 0.02 (1-sigma, worst case), pixel_pitch_mm 0.0056,
              fov_radius_deg 20 (circular), boresight_sbc [0, 1/sqrt2, -1/sqrt2], stars_used 3.
    [assumed] roll_sigma_deg 0 (an extra common roll on top of the geometric one; the seed only says
              the roll error is "larger", which the three-star geometry already makes it);
              star_choice "spread", candidate_stars 8 (the matcher keeps the 8 brightest stars of the
              field and solves with the best-spread three of them; see the module docstring);
              sun_margin_deg 10 (baffle: exclusion half-angle 30 deg from the boresight);
              earth_margin_deg 5 (atmosphere, about 2.3 deg for 100 km above the limb at 500 km, plus
              earthshine stray light);
              max_rate_deg_s 1.0 (star smear: 1 deg/s over an assumed 50 ms exposure is 0.05 deg, i.e.
              5.5 um, one pixel; it keeps the tracker usable during forward-motion-compensation imaging,
              about 0.61 deg/s pitch-back (docs/reference.md), and drops it during 2 deg/s slews);
              min_star_separation_deg 3 (star choice, see the module docstring).
    """
    focal_length_mm: float = 6.28
    across_sigma_deg: float = 0.02
    pixel_pitch_mm: float = 0.0056
    fov_radius_deg: float = 20.0
    boresight_sbc: tuple[float, float, float] = NOMINAL_BORESIGHT_SBC
    stars_used: int = 3
    roll_sigma_deg: float = 0.0
    sun_margin_deg: float = 10.0
    earth_margin_deg: float = 5.0
    max_rate_deg_s: float = 1.0
    min_star_separation_deg: float = 3.0
    star_choice: str = "spread"
    candidate_stars: int = 8

    def __post_init__(self) -> None:
        def real(name: str, lo: float, hi: float, lo_open: bool = False) -> None:
            v = getattr(self, name)
            if not is_finite_real(v, lo, hi, lo_open=lo_open):
                raise ValueError(f"{name}: {v!r} must be a finite number in "
                                 f"{'(' if lo_open else '['}{lo}, {hi}]")
        real("focal_length_mm", 0.0, 1e3, lo_open=True)
        real("across_sigma_deg", 0.0, 10.0)
        real("pixel_pitch_mm", 0.0, 1.0, lo_open=True)
        real("fov_radius_deg", 0.0, 80.0, lo_open=True)
        real("roll_sigma_deg", 0.0, 10.0)
        real("sun_margin_deg", 0.0, 90.0)
        real("earth_margin_deg", 0.0, 90.0)
        real("max_rate_deg_s", 0.0, 180.0, lo_open=True)
        real("min_star_separation_deg", 0.0, 2.0 * self.fov_radius_deg)
        if self.star_choice not in STAR_CHOICES:
            raise ValueError(f"star_choice: {self.star_choice!r} must be one of {', '.join(STAR_CHOICES)}")
        c = self.candidate_stars
        if isinstance(c, bool) or not isinstance(c, numbers.Integral) or not self.stars_used <= c <= 16:
            raise ValueError(f"candidate_stars: {c!r} must be an integer in [stars_used, 16]")
        s = self.stars_used
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or not 1 <= s <= len(STAR_FRAMES):
            raise ValueError(f"stars_used: {s!r} must be an integer in [1, {len(STAR_FRAMES)}] "
                             f"(one STR_STAR frame per star)")
        b = self.boresight_sbc
        try:
            a = np.asarray(b, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (3,) or not np.all(np.isfinite(a)) or float(a @ a) < 1e-24:
            raise ValueError(f"boresight_sbc: {b!r} must be a finite non-zero 3-vector")

    @property
    def centroid_sigma_mm(self) -> float:
        """1-sigma centroid error per image axis, f tan(across sigma) (thesis eq. 4.4.2)."""
        return self.focal_length_mm * math.tan(math.radians(self.across_sigma_deg))

    @property
    def centroid_sigma_pixels(self) -> float:
        return self.centroid_sigma_mm / self.pixel_pitch_mm


def project_to_image(v_sensor: np.ndarray, focal_length_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of sensor-frame vectors (k, 3) with v_z > 0: (x_mm, y_mm)."""
    v = np.atleast_2d(np.asarray(v_sensor, dtype=float))
    return focal_length_mm * v[:, 0] / v[:, 2], focal_length_mm * v[:, 1] / v[:, 2]


def centroid_to_sensor_vector(x_mm, y_mm, focal_length_mm: float) -> np.ndarray:
    """Inverse projection: unit vector(s) [x, y, f] / |[x, y, f]| in the sensor frame, shape (..., 3)."""
    x, y = np.broadcast_arrays(np.asarray(x_mm, dtype=float), np.asarray(y_mm, dtype=float))
    v = np.stack([x, y, np.full_like(x, focal_length_mm)], axis=-1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def centroid_to_body_vector(x_mm, y_mm, focal_length_mm: float, m_sb: np.ndarray) -> np.ndarray:
    """Measured unit vector(s) in body axes: M_sb^T [x, y, f] / |.|."""
    return centroid_to_sensor_vector(x_mm, y_mm, focal_length_mm) @ np.asarray(m_sb)


def perturb_centroids(x_mm: np.ndarray, y_mm: np.ndarray, normals: np.ndarray,
                      params: StarTrackerParams) -> tuple[np.ndarray, np.ndarray]:
    """Roll the image about its centre by normals[6] * roll sigma, then add normals[0:k] and
    normals[3:3+k] times the centroid sigma to x and y (k = len(x_mm) <= 3)."""
    k = len(x_mm)
    d = float(normals[6]) * math.radians(params.roll_sigma_deg)
    c, s = math.cos(d), math.sin(d)
    sigma = params.centroid_sigma_mm
    return (c * x_mm - s * y_mm + sigma * normals[0:k],
            s * x_mm + c * y_mm + sigma * normals[3:3 + k])


@dataclass
class StarTrackerSample:
    """One sample: what the three frames carry, plus the unquantised values for tests."""
    valid: bool
    reason: str | None                 # None when valid, else EXCLUDED_* / TOO_FEW_STARS
    star_ids: tuple[int, ...]          # len stars_used when valid, else ()
    x_mm: np.ndarray                   # noisy, before quantisation
    y_mm: np.ndarray
    x_raw: tuple[int, ...]             # DBC raw (LSB units), saturated
    y_raw: tuple[int, ...]
    x_true_mm: np.ndarray              # noise-free projection
    y_true_mm: np.ndarray


class StarTrackerModel:
    """The sensor without the bus: ``sample(truth, rng)`` -> StarTrackerSample."""

    def __init__(self, params: StarTrackerParams, lsb_mm: float, raw_min: int, raw_max: int,
                 stars: StarCatalogue | None = None) -> None:
        self.p = params
        self.stars = default_star_catalogue() if stars is None else stars
        self.m_sb = sensor_from_body(params.boresight_sbc)
        self.boresight_sbc = self.m_sb[2].copy()
        self.lsb_mm = lsb_mm
        self.raw_min, self.raw_max = raw_min, raw_max
        self._fov_rad = math.radians(params.fov_radius_deg)
        self._cos_fov = math.cos(self._fov_rad)
        self._cos_sun = math.cos(self._fov_rad + math.radians(params.sun_margin_deg))
        self._earth_extra_rad = self._fov_rad + math.radians(params.earth_margin_deg)
        self._max_rate_rad_s = math.radians(params.max_rate_deg_s)
        self._cos_sep = math.cos(math.radians(params.min_star_separation_deg))
        self._empty = np.zeros(0)

    def exclusion(self, boresight_eci: np.ndarray, w_bi_sbc, world) -> str | None:
        """Why no solution can be made (EXCLUDED_*), or None."""
        wx, wy, wz = (float(c) for c in w_bi_sbc)
        if wx * wx + wy * wy + wz * wz > self._max_rate_rad_s ** 2:
            return EXCLUDED_RATE
        if world is None:
            return None
        bx, by, bz = (float(c) for c in boresight_eci)
        if world.sunlit_fraction > 0.0:
            sx, sy, sz = world.sun_eci
            if bx * sx + by * sy + bz * sz > self._cos_sun:
                return EXCLUDED_SUN
        rx, ry, rz = world.r_eci_m
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        limit = math.asin(min(1.0, EARTH_RADIUS_M / r)) + self._earth_extra_rad
        if limit >= math.pi or -(bx * rx + by * ry + bz * rz) / r > math.cos(limit):
            return EXCLUDED_EARTH
        return None

    def choose_stars(self, boresight_eci: np.ndarray) -> list[int]:
        """The deterministic star choice of the module docstring (fewer if the field is poor)."""
        dirs = self.stars.directions_eci
        want = self.p.stars_used if self.p.star_choice == "brightest" else self.p.candidate_stars
        picked: list[int] = []
        for sid in self.stars.stars_within_cos(boresight_eci, self._cos_fov):
            d = dirs[sid]
            if all(float(d @ dirs[q]) < self._cos_sep for q in picked):
                picked.append(int(sid))
                if len(picked) == want:
                    break
        if self.p.star_choice == "brightest" or len(picked) <= self.p.stars_used:
            return picked[:self.p.stars_used]
        # directions about the boresight stand in for image points (the same to first order)
        pts = dirs[picked] - np.outer(dirs[picked] @ boresight_eci, boresight_eci)
        best, best_spread = None, -1.0
        for combo in itertools.combinations(range(len(picked)), self.p.stars_used):
            p = pts[list(combo)]
            spread = float(((p - p.mean(axis=0)) ** 2).sum())
            if spread > best_spread + 1e-15:
                best, best_spread = combo, spread
        return [picked[i] for i in best]

    def _invalid(self, reason: str) -> StarTrackerSample:
        e = self._empty
        return StarTrackerSample(False, reason, (), e, e, (), (), e, e)

    def sample(self, truth, rng: np.random.Generator) -> StarTrackerSample:
        normals = rng.standard_normal(7)
        dcm_bi = np.asarray(truth.dcm_bi, dtype=float)
        boresight_eci = self.boresight_sbc @ dcm_bi          # A^T b
        reason = self.exclusion(boresight_eci, truth.w_bi_sbc, truth.world)
        if reason is not None:
            return self._invalid(reason)
        ids = self.choose_stars(boresight_eci)
        if len(ids) < self.p.stars_used:
            return self._invalid(TOO_FEW_STARS)
        v_s = self.stars.directions_eci[ids] @ (self.m_sb @ dcm_bi).T
        xt, yt = project_to_image(v_s, self.p.focal_length_mm)
        x, y = perturb_centroids(xt, yt, normals, self.p)
        lo, hi, inv = self.raw_min, self.raw_max, 1.0 / self.lsb_mm
        x_raw = tuple(min(hi, max(lo, round(float(v) * inv))) for v in x)
        y_raw = tuple(min(hi, max(lo, round(float(v) * inv))) for v in y)
        return StarTrackerSample(True, None, tuple(ids), x, y, x_raw, y_raw, xt, yt)


def _xy_signal(spec: FrameSpec):
    """The X signal of a STR_STAR frame, whose Y must share its scale and range."""
    sig = {s.name: s for s in spec.signals}
    x, y = sig["X"], sig["Y"]
    if (x.scale, x.raw_min, x.raw_max) != (y.scale, y.raw_min, y.raw_max):
        raise ValueError(f"{spec.name}: X and Y must share scale and range")
    return x


class StarTrackerNode(SampledSensorNode):
    """CAN node STR: on SYNC ticks with tick % period_ticks == phase_ticks it samples and sends
    STR_STAR1..3 (STAR_ID, VALID, X, Y), one star each; without a solution all three carry VALID=0,
    STAR_ID=0, X=Y=0. HB_STR each ``heartbeat_ticks`` (plant/devices/sampled_sensor.py). ``stars``:
    the star catalogue (default bus/star_catalogue.py's)."""

    name = "STR"
    data_frames = STAR_FRAMES
    payload = ("STAR_ID", "VALID", "X", "Y")
    params_cls = StarTrackerParams
    _NO_SOLUTION = ((0, 0, 0, 0),) * len(STAR_FRAMES)

    def __init__(self, catalogue: Catalogue, params: StarTrackerParams, truth, rng: np.random.Generator,
                 period_ticks: int, phase_ticks: int = 0, heartbeat_ticks: int = HEARTBEAT_TICKS,
                 stars: StarCatalogue | None = None) -> None:
        super().__init__(catalogue, params, truth, rng, period_ticks, phase_ticks, heartbeat_ticks)
        layouts = {(x.scale, x.raw_min, x.raw_max) for x in (_xy_signal(catalogue[n]) for n in STAR_FRAMES)}
        if len(layouts) != 1:
            raise ValueError(f"{', '.join(STAR_FRAMES)}: X and Y must share one scale and range in all three "
                             f"frames (one model quantises every star), found {sorted(layouts)}")
        lsb_mm, raw_min, raw_max = layouts.pop()
        self.model = StarTrackerModel(params, lsb_mm, raw_min, raw_max, stars)
        self.last_sample: StarTrackerSample | None = None
        self.valid_samples = 0
        self.invalid_reasons: Counter = Counter()

    def check_frame(self, spec: FrameSpec) -> None:
        _xy_signal(spec)

    def measure(self) -> tuple[tuple[int, int, int, int], ...]:
        s = self.model.sample(self.truth, self.rng)
        self.last_sample = s
        if not s.valid:
            self.invalid_reasons[s.reason] += 1
            return self._NO_SOLUTION
        self.valid_samples += 1
        n = len(s.star_ids)
        return tuple((s.star_ids[i], 1, s.x_raw[i], s.y_raw[i]) if i < n else (0, 0, 0, 0)
                     for i in range(len(STAR_FRAMES)))
