"""Reference (target) attitude generators: nadir, sun tracking, FMC imaging, ground-target tracking.

Each returns a :class:`Reference`: ``q_ti`` the target frame relative to inertial (ECI J2000, scalar
last, ``A(q_ti)`` maps ECI components to target components) and ``w_ti_t`` the target frame's rate
relative to inertial in target axes (rad/s), from the onboard orbit knowledge ``r_eci`` (m) and
``v_eci`` (m/s) at time ``t_s``.  A target frame is built as three ECI unit vectors X, Y, Z, the rows
of ``A(q_ti)``; the body is to be brought onto it (+Z body = imager boresight, -Y body = solar
panel, docs/reference.md).

(a) Nadir = ORC (docs/reference.md "Frames")::

        Z = -r / |r|,  Y = -(r x v) / |r x v|,  X = Y x Z,   w_ti_t = [0, -w_o, 0],  w_o = |r x v| / |r|^2

    (exact for the instantaneous orbit plane; the plane's slow J2 precession is neglected).

(b) Sun tracking: -Y toward the sun ``s`` (ECI unit vector), +Z as close to nadir ``n`` as the first
    constraint allows, i.e. the projection of nadir on the plane normal to ``s``::

        Y = -s,  Z = (n - (n . s) s) / |n - (n . s) s|,  X = Y x Z

    Undefined when the sun is along nadir (|n x s| < 1e-6: then Z is taken from the velocity
    direction projected likewise, and ``Reference.degenerate`` is set).  The rate is a central
    difference of the attitude over +-``rate_dt_s`` (orbit propagated two-body, the sun's 1 deg/day
    neglected).

(c) FMC imaging (forward motion compensation factor K, docs/reference.md: K = 4 gives about 0.61 deg/s at
    500 km).  The satellite passes over the ground at the sub-satellite speed ``Vg = |v| R / |r|``
    (spherical earth of radius R, earth rotation neglected) at height ``h = |r| - R``.  The boresight,
    pitched by ``theta`` about the (rolled) ORC Y axis (theta > 0 looks forward, along +X), meets the
    ground about ``L tan(theta)`` ahead of where it meets it unpitched, ``L`` being the slant range.
    Asking that ground point to move at ``Vg' / K`` and to be under the boresight's unpitched ground
    point at the window centre ``t_c`` gives, in the tangent plane (flat earth) around that point::

        tan(theta(t)) = -(1 - 1/K) Vg' (t - t_c) / L
        dtheta/dt     = -(1 - 1/K) (Vg' / L) / (1 + tan^2 theta)       (= -(1 - 1/K) Vg / h at t_c, no roll)

    so the pitch runs from +a to -a over the window, about linearly (0.607 deg/s at t_c for 500 km,
    K = 4).  An optional roll offset ``phi`` (rotation about ORC X, positive turns +Z towards -Y_orc)
    is applied first; for it ``L`` and ``Vg'`` are taken on the sphere (with phi = 0 they are h and Vg)::

        L   = |r| cos(phi) - sqrt(R^2 - |r|^2 sin^2(phi))      slant range to the ground
        Vg' = Vg cos(psi),  sin(psi) = L sin(phi) / R          ground speed of the strip psi off track

    (the flat-earth slant h / cos(phi) is 1.3 % short at 30 deg, which would make the ground point move
    4 % too slowly at K = 4, since the pitch term is (1 - 1/K) of the motion).  |phi| is limited to
    30 deg [seed: the star tracker is mounted for imaging with a 30 deg roll offset]: beyond it
    ValueError.  Frames: ``q_ti = q_pitch (x) q_roll (x) q_oi``; rate
    ``w_ti_t = [0, dtheta/dt, 0] + A_tr A_ro [0, -w_o, 0]``.  Outside the window the pitch is held at
    its end value with zero pitch rate and ``in_window`` is False.

(d) Target tracking: +Z toward a ground target at geodetic latitude, longitude, height (WGS-84), its
    ECEF position rotated to ECI by the caller's ``ecef_to_eci(t_s) -> 3x3`` (the onboard earth
    rotation model belongs to the time/frames module), with Y as close as possible to the ORC Y axis
    (negative orbit normal)::

        Z = (r_tgt - r) / |r_tgt - r|,  Y = (y_o - (y_o . Z) Z) / |...|,  X = Y x Z

    Rate by central difference as in (b).  ``visible`` tells whether the satellite is above the
    target's geocentric horizon.

WGS-84 (NIMA TR8350.2): a = 6378137 m, f = 1 / 298.257223563, GM = 3.986004418e14 m^3/s^2.
Geodetic to ECEF: ``N = a / sqrt(1 - e^2 sin^2 lat)``, ``x = (N + h) cos lat cos lon``,
``y = (N + h) cos lat sin lon``, ``z = (N (1 - e^2) + h) sin lat``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from flightsw.adcs import quaternion as quat
from flightsw.adcs.onboard.orbit import rot1, rot2
from flightsw.checks import check_finite, check_positive, check_vector3_f

EcefToEci = Callable[[float], np.ndarray]


@dataclass(frozen=True)
class EarthModel:
    """``gm_m3_s2`` [WGS-84], ``wgs84_a_m`` and ``wgs84_inv_f`` [WGS-84], ``mean_radius_m`` for the FMC
    ground speed and height [IUGG mean radius 6371.0088 km]."""

    gm_m3_s2: float = 3.986004418e14
    wgs84_a_m: float = 6378137.0
    wgs84_inv_f: float = 298.257223563
    mean_radius_m: float = 6371008.8

    def __post_init__(self) -> None:
        for name in ("gm_m3_s2", "wgs84_a_m", "wgs84_inv_f", "mean_radius_m"):
            check_positive(name, getattr(self, name))
        if self.wgs84_inv_f <= 1.0:
            raise ValueError(f"wgs84_inv_f: {self.wgs84_inv_f!r}, expected > 1")


@dataclass(frozen=True)
class ReferenceParams:
    """``rate_dt_s`` half-interval of the central difference for the finite-difference rates [assumed,
    1 s: the two-body step error is < 1 mm, the attitude curvature error ~ (w dt)^2]; ``fmc_factor`` K
    [seed: 4]; ``fmc_window_s`` imaging window length centred on t_c [assumed, 60 s: +-17.6 deg of pitch
    at 500 km, K = 4]; ``max_roll_offset_rad`` [seed: 30 deg]; ``earth``."""

    rate_dt_s: float = 1.0
    fmc_factor: float = 4.0
    fmc_window_s: float = 60.0
    max_roll_offset_rad: float = math.radians(30.0)
    earth: EarthModel = EarthModel()

    def __post_init__(self) -> None:
        check_positive("rate_dt_s", self.rate_dt_s)
        if check_finite("fmc_factor", self.fmc_factor) < 1.0:
            raise ValueError(f"fmc_factor: {self.fmc_factor!r}, expected K >= 1 (1 = no compensation)")
        check_positive("fmc_window_s", self.fmc_window_s)
        r = check_positive("max_roll_offset_rad", self.max_roll_offset_rad)
        if r >= math.pi / 2:
            raise ValueError(f"max_roll_offset_rad: {r!r}, expected < pi/2")
        if not isinstance(self.earth, EarthModel):
            raise ValueError(f"earth: expected an EarthModel, got {self.earth!r}")


@dataclass(frozen=True)
class Reference:
    """``q_ti`` target attitude (scalar last), ``w_ti_t`` its rate (rad/s, target axes), ``mode``;
    mode-specific extras: ``degenerate`` (sun along nadir), ``pitch_rad`` / ``pitch_rate_rad_s`` /
    ``in_window`` (FMC), ``visible`` / ``range_m`` (target tracking)."""

    q_ti: np.ndarray
    w_ti_t: np.ndarray
    mode: str
    degenerate: bool = False
    pitch_rad: Optional[float] = None
    pitch_rate_rad_s: Optional[float] = None
    in_window: Optional[bool] = None
    visible: Optional[bool] = None
    range_m: Optional[float] = None

    def dcm(self) -> np.ndarray:
        """``A(q_ti)``: rows are the target X, Y, Z axes in ECI."""
        return quat.to_dcm(self.q_ti)


# ----------------------------------------------------------------------------- helpers
# Plain floats and tuples inside (flightsw/adcs/quaternion.py: numpy's per-call cost dominates at
# 3 elements), in the order of operations of the earlier numpy form, so the same bits.

Vec3 = tuple[float, float, float]


def _unit(name: str, v: Sequence[float]) -> Vec3:
    n = quat.norm_f(v)
    if n < 1e-12:
        raise ValueError(f"{name}: zero vector")
    v0, v1, v2 = v
    return (v0 / n, v1 / n, v2 / n)


def _neg_unit(v: Sequence[float]) -> Vec3:
    """-v / |v| (as numpy's ``-v / norm(v)``)."""
    n = quat.norm_f(v)
    v0, v1, v2 = v
    return (-v0 / n, -v1 / n, -v2 / n)


def _state(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float]) -> tuple[Vec3, Vec3]:
    r = check_vector3_f("r_eci_m", r_eci_m)
    v = check_vector3_f("v_eci_m_s", v_eci_m_s)
    nr = quat.norm_f(r)
    if nr < 1e3:
        raise ValueError(f"r_eci_m: {np.array(r)!r} is not an orbit position (m)")
    if quat.norm_f(quat.cross_f(r, v)) < 1e-9 * nr * max(quat.norm_f(v), 1e-30):
        raise ValueError("v_eci_m_s: parallel to r_eci_m (no orbit plane)")
    return r, v


def _rate_from_attitudes(q_before: Sequence[float], q_after: Sequence[float], dt_s: float) -> Vec3:
    dq = quat.normalise_f(quat.multiply_f(q_after, quat.conjugate_f(q_before)))
    s = quat.norm_f(dq[:3])
    if s < 1e-15:
        return (0.0, 0.0, 0.0)
    phi = 2.0 * math.atan2(s, dq[3])
    return ((dq[0] / s) * phi / dt_s, (dq[1] / s) * phi / dt_s, (dq[2] / s) * phi / dt_s)


def rate_from_attitudes(q_before: Sequence[float], q_after: Sequence[float], dt_s: float) -> np.ndarray:
    """Mean rate (rad/s, frame axes) turning ``q_before`` into ``q_after`` over ``dt_s``.

    ``q_after = dq (x) q_before`` with ``dq = [u sin(phi/2), cos(phi/2)]`` (``quat.propagate``), so
    ``w = u phi / dt``; used as a central difference over 2 dt it is second-order accurate at the
    middle.
    """
    return np.array(_rate_from_attitudes(np.asarray(q_before, float).tolist(),
                                         np.asarray(q_after, float).tolist(), dt_s))


def _two_body(r: Sequence[float], v: Sequence[float], h: float, gm: float) -> tuple[Vec3, Vec3]:
    """:func:`propagate_two_body` on floats (same operations, same order)."""
    ngm = -gm

    def acc(x0, x1, x2):
        n3 = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2) ** 3
        return (ngm * x0 / n3, ngm * x1 / n3, ngm * x2 / n3)
    r0, r1, r2 = r
    v0, v1, v2 = v
    hh = 0.5 * h
    a1 = acc(r0, r1, r2)                                   # k1v; k1r = v
    b0, b1, b2 = v0 + hh * a1[0], v1 + hh * a1[1], v2 + hh * a1[2]          # k2r
    a2 = acc(r0 + hh * v0, r1 + hh * v1, r2 + hh * v2)     # k2v
    c0, c1, c2 = v0 + hh * a2[0], v1 + hh * a2[1], v2 + hh * a2[2]          # k3r
    a3 = acc(r0 + hh * b0, r1 + hh * b1, r2 + hh * b2)     # k3v
    d0, d1, d2 = v0 + h * a3[0], v1 + h * a3[1], v2 + h * a3[2]             # k4r
    a4 = acc(r0 + h * c0, r1 + h * c1, r2 + h * c2)        # k4v
    h6 = h / 6.0
    return ((r0 + h6 * (v0 + 2 * b0 + 2 * c0 + d0), r1 + h6 * (v1 + 2 * b1 + 2 * c1 + d1),
             r2 + h6 * (v2 + 2 * b2 + 2 * c2 + d2)),
            (v0 + h6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0]), v1 + h6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1]),
             v2 + h6 * (a1[2] + 2 * a2[2] + 2 * a3[2] + a4[2])))


def propagate_two_body(r_eci_m: np.ndarray, v_eci_m_s: np.ndarray, dt_s: float,
                       gm_m3_s2: float = EarthModel().gm_m3_s2) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``r'' = -GM r / |r|^3`` over ``dt_s`` (either sign)."""
    r, v = _two_body(np.asarray(r_eci_m, float).tolist(), np.asarray(v_eci_m_s, float).tolist(),
                     float(dt_s), gm_m3_s2)
    return np.array(r), np.array(v)


def _fd_rate(frame_at: Callable[[Vec3, Vec3, float], Sequence[float]],
             r: Vec3, v: Vec3, t_s: float, params: ReferenceParams) -> Vec3:
    dt = params.rate_dt_s
    rm, vm = _two_body(r, v, -dt, params.earth.gm_m3_s2)
    rp, vp = _two_body(r, v, dt, params.earth.gm_m3_s2)
    return _rate_from_attitudes(frame_at(rm, vm, t_s - dt), frame_at(rp, vp, t_s + dt), 2.0 * dt)


# ----------------------------------------------------------------------------- (a) nadir

def _orc_axes(r: Vec3, v: Vec3) -> tuple[Vec3, Vec3, Vec3]:
    z = _neg_unit(r)
    c0, c1, c2 = quat.cross_f(r, v)
    y = _unit("r x v", (-c0, -c1, -c2))
    return quat.cross_f(y, z), y, z


def orc_axes(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float]) -> np.ndarray:
    """``A_oi``: rows X_o, Y_o, Z_o of the orbit reference frame in ECI."""
    return np.array(_orc_axes(*_state(r_eci_m, v_eci_m_s)))


def _orbit_rate(r: Vec3, v: Vec3) -> float:
    return quat.norm_f(quat.cross_f(r, v)) / quat.dot_f(r, r)


def orbit_rate(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float]) -> float:
    """``w_o = |r x v| / |r|^2`` (rad/s), the ORC frame's instantaneous rate about -Y_o."""
    return _orbit_rate(*_state(r_eci_m, v_eci_m_s))


def nadir(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float]) -> Reference:
    """(a) Nadir pointing: the ORC frame, rate ``[0, -w_o, 0]``."""
    r, v = _state(r_eci_m, v_eci_m_s)
    return Reference(np.array(quat.from_axes_f(*_orc_axes(r, v))), np.array([0.0, -_orbit_rate(r, v), 0.0]), "nadir")


# ----------------------------------------------------------------------------- (b) sun tracking

def _sun_frame(r: Vec3, v: Vec3, s: Vec3) -> tuple[tuple[float, float, float, float], bool]:
    n0, n1, n2 = _neg_unit(r)
    s0, s1, s2 = s
    y = (-s0, -s1, -s2)
    c = n0 * s0 + n1 * s1 + n2 * s2
    zp = (n0 - c * s0, n1 - c * s1, n2 - c * s2)
    degenerate = quat.norm_f(zp) < 1e-6
    if degenerate:
        h0, h1, h2 = _unit("v_eci_m_s", v)
        c = h0 * s0 + h1 * s1 + h2 * s2
        zp = (h0 - c * s0, h1 - c * s1, h2 - c * s2)
    nz = quat.norm_f(zp)
    z = (zp[0] / nz, zp[1] / nz, zp[2] / nz)
    return quat.from_axes_f(quat.cross_f(y, z), y, z), degenerate


def sun_tracking(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float], sun_eci: Sequence[float],
                 t_s: float = 0.0, params: ReferenceParams = ReferenceParams()) -> Reference:
    """(b) -Y toward the sun, +Z nearest nadir; rate by central difference."""
    r, v = _state(r_eci_m, v_eci_m_s)
    s = _unit("sun_eci", check_vector3_f("sun_eci", sun_eci))
    check_finite("t_s", t_s)
    q, degenerate = _sun_frame(r, v, s)
    w = _fd_rate(lambda rr, vv, _t: _sun_frame(rr, vv, s)[0], r, v, t_s, params)
    return Reference(np.array(q), np.array(w), "sun_tracking", degenerate=degenerate)


# ----------------------------------------------------------------------------- (c) FMC imaging

def _fmc_geometry(r: Vec3, v: Vec3, earth: EarthModel) -> tuple[float, float]:
    rn = quat.norm_f(r)
    h = rn - earth.mean_radius_m
    if h <= 0.0:
        raise ValueError(f"r_eci_m: |r| = {rn!r} m is below the earth's surface")
    return quat.norm_f(v) * earth.mean_radius_m / rn, h


def fmc_geometry(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float],
                 earth: EarthModel = EarthModel()) -> tuple[float, float]:
    """Ground speed ``Vg = |v| R / |r|`` (m/s) and height ``h = |r| - R`` (m), spherical earth."""
    return _fmc_geometry(*_state(r_eci_m, v_eci_m_s), earth)


def fmc_pitch(t_s: float, t_centre_s: float, ground_speed_m_s: float, height_m: float,
              roll_offset_rad: float = 0.0, params: ReferenceParams = ReferenceParams()) -> tuple[float, float, bool]:
    """FMC pitch angle (rad), pitch rate relative to ORC (rad/s) and whether t is inside the window.

    ``ground_speed_m_s`` Vg and ``height_m`` h as from :func:`fmc_geometry` (same earth radius).
    """
    t = check_finite("t_s", t_s)
    tc = check_finite("t_centre_s", t_centre_s)
    vg = check_positive("ground_speed_m_s", ground_speed_m_s)
    h = check_positive("height_m", height_m)
    roll = check_finite("roll_offset_rad", roll_offset_rad)
    if abs(roll) > params.max_roll_offset_rad:
        raise ValueError(f"roll_offset_rad: {math.degrees(roll):.3f} deg exceeds the "
                         f"{math.degrees(params.max_roll_offset_rad):.3f} deg limit (max_roll_offset_rad)")
    half = 0.5 * params.fmc_window_s
    inside = abs(t - tc) <= half
    tau = min(max(t - tc, -half), half)
    big_r = params.earth.mean_radius_m
    r = big_r + h
    slant = r * math.cos(roll) - math.sqrt(big_r * big_r - (r * math.sin(roll)) ** 2)
    cos_psi = math.sqrt(1.0 - (slant * math.sin(roll) / big_r) ** 2)
    c = (1.0 - 1.0 / params.fmc_factor) * vg * cos_psi / slant
    u = -c * tau
    theta = math.atan(u)
    rate = -c / (1.0 + u * u) if inside else 0.0
    return theta, rate, inside


def fmc_imaging(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float], t_s: float, t_centre_s: float,
                roll_offset_rad: float = 0.0, params: ReferenceParams = ReferenceParams()) -> Reference:
    """(c) FMC imaging: ORC, then the roll offset about X, then the FMC pitch about the rolled Y."""
    r, v = _state(r_eci_m, v_eci_m_s)
    a_oi = np.array(_orc_axes(r, v))
    w_o = _orbit_rate(r, v)
    vg, h = _fmc_geometry(r, v, params.earth)
    theta, theta_dot, inside = fmc_pitch(t_s, t_centre_s, vg, h, roll_offset_rad, params)
    a_ro = rot1(float(roll_offset_rad))       # the frame rolled about X: its axes in ORC, as rows
    a_tr = rot2(theta)                        # then pitched about the rolled Y (+theta turns Z to +X)
    # the two rotations stay numpy products: OpenBLAS rounds them with fused multiply-adds, which
    # plain floats (no math.fma before Python 3.13) cannot reproduce bit for bit
    a_tro = a_tr @ a_ro
    a_ti = a_tro @ a_oi
    w0, w1, w2 = (a_tro @ np.array([0.0, -w_o, 0.0])).tolist()
    return Reference(np.array(quat.from_dcm_f(a_ti.ravel().tolist())), np.array([0.0 + w0, theta_dot + w1, 0.0 + w2]),
                     "fmc_imaging", pitch_rad=theta, pitch_rate_rad_s=theta_dot, in_window=inside)


# ----------------------------------------------------------------------------- (d) target tracking

def geodetic_to_ecef(lat_rad: float, lon_rad: float, height_m: float,
                     earth: EarthModel = EarthModel()) -> np.ndarray:
    """WGS-84 geodetic latitude, longitude (rad) and ellipsoidal height (m) to ECEF (m)."""
    lat = check_finite("lat_rad", lat_rad)
    lon = check_finite("lon_rad", lon_rad)
    h = check_finite("height_m", height_m)
    if abs(lat) > math.pi / 2:
        raise ValueError(f"lat_rad: {lat!r}, expected within +-pi/2")
    f = 1.0 / earth.wgs84_inv_f
    e2 = f * (2.0 - f)
    sl, cl = math.sin(lat), math.cos(lat)
    n = earth.wgs84_a_m / math.sqrt(1.0 - e2 * sl * sl)
    return np.array([(n + h) * cl * math.cos(lon), (n + h) * cl * math.sin(lon), (n * (1.0 - e2) + h) * sl])


def _target_frame(r: Vec3, v: Vec3, r_tgt: Sequence[float]) -> tuple[float, float, float, float]:
    t0, t1, t2 = r_tgt
    z = _unit("line of sight", (t0 - r[0], t1 - r[1], t2 - r[2]))
    y_o = _neg_unit(quat.cross_f(r, v))
    c = quat.dot_f(y_o, z)
    yp = (y_o[0] - c * z[0], y_o[1] - c * z[1], y_o[2] - c * z[2])
    if quat.norm_f(yp) < 1e-9:       # target along the orbit normal: keep X near the velocity
        nv = quat.norm_f(v)
        yp = quat.cross_f(z, (v[0] / nv, v[1] / nv, v[2] / nv))
    ny = quat.norm_f(yp)
    y = (yp[0] / ny, yp[1] / ny, yp[2] / ny)
    return quat.from_axes_f(quat.cross_f(y, z), y, z)


def _target_eci(ecef_to_eci: EcefToEci, t: float, r_ecef: np.ndarray) -> list[float]:
    m = np.asarray(ecef_to_eci(t), dtype=float)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise ValueError(f"ecef_to_eci: expected a finite 3x3 matrix at t = {t!r}, got {m!r}")
    return (m @ r_ecef).tolist()         # a numpy product: OpenBLAS's fused multiply-adds (see fmc_imaging)


def target_tracking(r_eci_m: Sequence[float], v_eci_m_s: Sequence[float], t_s: float,
                    lat_rad: float, lon_rad: float, height_m: float, ecef_to_eci: EcefToEci,
                    params: ReferenceParams = ReferenceParams()) -> Reference:
    """(d) +Z on a ground target, Y nearest the ORC Y axis; rate by central difference."""
    r, v = _state(r_eci_m, v_eci_m_s)
    t = check_finite("t_s", t_s)
    r_ecef = geodetic_to_ecef(lat_rad, lon_rad, height_m, params.earth)
    r_tgt = _target_eci(ecef_to_eci, t, r_ecef)
    q = _target_frame(r, v, r_tgt)
    w = _fd_rate(lambda rr, vv, tt: _target_frame(rr, vv, _target_eci(ecef_to_eci, tt, r_ecef)), r, v, t, params)
    los = (r[0] - r_tgt[0], r[1] - r_tgt[1], r[2] - r_tgt[2])
    visible = bool(quat.dot_f(los, r_tgt) > 0.0)
    return Reference(np.array(q), np.array(w), "target_tracking", visible=visible, range_m=quat.norm_f(los))
