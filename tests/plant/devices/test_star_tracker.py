"""Star tracker emulator against the seed numbers (thesis Sec. 4.4.3, docs/reference.md "Sensors")."""
import dataclasses
import math

import numpy as np
import pytest

from bus.star_catalogue import direction_eci
from bus.star_tracker_frame import sensor_from_body
from plant.devices.star_tracker import (EXCLUDED_EARTH, EXCLUDED_RATE, EXCLUDED_SUN, StarTrackerModel,
                                        StarTrackerNode, StarTrackerParams, centroid_to_body_vector,
                                        centroid_to_sensor_vector, perturb_centroids, project_to_image)
from plant.truth import Truth
from plant.world.environment import World

# Seed numbers (docs/reference.md / thesis eq. 4.4.2)
FOCAL_MM = 6.28
ACROSS_SIGMA_DEG = 0.02
CENTROID_SIGMA_MM = 0.0022                    # 6.28 tan(0.02 deg), as the thesis rounds it
PIXEL_MM = 0.0056
FOV_DEG = 20.0
BORESIGHT_SBC = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
# Assumed defaults stated in plant/devices/star_tracker.py: no extra common roll (the roll error is the
# one the three stars' geometry gives the centroid noise)
ROLL_SIGMA_DEG = 0.0
SUN_MARGIN_DEG = 10.0
EARTH_MARGIN_DEG = 5.0
MAX_RATE_DEG_S = 1.0
# DBC: STR_STAR*.X/Y 16-bit signed, 0.0001 mm
LSB_MM = 1e-4
R_EARTH_M = 6378137.0


def dcm_pointing(boresight_eci, body_boresight=BORESIGHT_SBC, seed_axis=(0.3, -0.5, 0.8)):
    """A body attitude dcm_bi with dcm_bi @ boresight_eci = body_boresight."""
    def triad(a, ref):
        a = np.asarray(a, float) / np.linalg.norm(a)
        p = np.asarray(ref, float) - np.dot(ref, a) * a
        p /= np.linalg.norm(p)
        return np.column_stack([a, p, np.cross(a, p)])
    return triad(body_boresight, [1.0, 0.0, 0.0]) @ triad(boresight_eci, seed_axis).T


def rot_about(axis, angle_rad, v):
    """Rotate vector v by angle about unit axis (Rodrigues)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return (v * math.cos(angle_rad) + np.cross(axis, v) * math.sin(angle_rad)
            + axis * np.dot(axis, v) * (1 - math.cos(angle_rad)))


def roll_frame(angle_rad):
    """Frame rotation about X: v_body = R v_orc for a roll of the body by +angle."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def model(params=StarTrackerParams()):
    return StarTrackerModel(params, LSB_MM, -32768, 32767)


@pytest.fixture(scope="module")
def world():
    return World()


# ---------------------------------------------------------------- parameters and frames

def test_seed_defaults_and_centroid_sigma():
    p = StarTrackerParams()
    assert p.focal_length_mm == FOCAL_MM and p.across_sigma_deg == ACROSS_SIGMA_DEG
    assert p.fov_radius_deg == FOV_DEG and p.stars_used == 3 and p.pixel_pitch_mm == PIXEL_MM
    assert np.allclose(p.boresight_sbc, BORESIGHT_SBC)
    assert p.centroid_sigma_mm == pytest.approx(CENTROID_SIGMA_MM, rel=0.01)
    assert p.centroid_sigma_pixels == pytest.approx(0.4, abs=0.02)          # "about 0.4 pixel"
    assert p.roll_sigma_deg == 0.0 and p.star_choice == "spread"         # roll from geometry only


def test_projection_and_inverse_round_trip():
    rng = np.random.default_rng(3)
    m = sensor_from_body(BORESIGHT_SBC)
    for _ in range(50):
        off = math.radians(rng.uniform(0, FOV_DEG))
        az = rng.uniform(0, 2 * math.pi)
        v_s = np.array([[math.sin(off) * math.cos(az), math.sin(off) * math.sin(az), math.cos(off)]])
        x, y = project_to_image(v_s, FOCAL_MM)
        assert math.hypot(x[0], y[0]) == pytest.approx(FOCAL_MM * math.tan(off))
        assert np.allclose(centroid_to_sensor_vector(x, y, FOCAL_MM), v_s, atol=1e-14)
        assert np.allclose(centroid_to_body_vector(x, y, FOCAL_MM, m), v_s @ m, atol=1e-14)
    # the FOV edge fits the DBC X/Y range (+-3.2767 mm)
    assert FOCAL_MM * math.tan(math.radians(FOV_DEG)) < 3.2767


# ---------------------------------------------------------------- noise statistics

def test_centroid_noise_at_the_image_centre_is_0p02_deg_per_axis():
    p = StarTrackerParams(roll_sigma_deg=0.0)
    rng = np.random.default_rng(11)
    n = 20000
    ex, ey = [], []
    zero = np.zeros(3)
    for z in rng.standard_normal((n, 7)):
        x, y = perturb_centroids(zero, zero, z, p)
        u = centroid_to_sensor_vector(x, y, FOCAL_MM)         # true vector: the boresight
        ex.extend(np.degrees(np.arctan2(u[:, 0], u[:, 2])))
        ey.extend(np.degrees(np.arctan2(u[:, 1], u[:, 2])))
    assert np.std(ex) == pytest.approx(ACROSS_SIGMA_DEG, rel=0.03)
    assert np.std(ey) == pytest.approx(ACROSS_SIGMA_DEG, rel=0.03)
    assert abs(np.mean(ex)) < 0.001 and abs(np.mean(ey)) < 0.001
    assert abs(np.corrcoef(ex, ey)[0, 1]) < 0.03


@pytest.fixture(scope="module")
def random_samples(random_dcm):
    """Samples at random attitudes (no world: only the rate is checked), default parameters."""
    p = StarTrackerParams()
    m = model(p)
    rng_att = np.random.default_rng(2024)
    rng = np.random.default_rng(99)
    out = []
    for _ in range(3000):
        truth = Truth(dcm_bi=random_dcm(rng_att))
        s = m.sample(truth, rng)
        assert s.valid
        out.append((truth.dcm_bi, s))
    return m, out


def test_three_stars_in_the_fov_always_separated(random_samples, angle_deg):
    m, samples = random_samples
    for dcm, s in samples[:500]:
        b_eci = dcm.T @ BORESIGHT_SBC
        assert len(set(s.star_ids)) == 3
        for sid in s.star_ids:
            assert angle_deg(direction_eci(sid), b_eci) <= FOV_DEG
        # image within the FOV circle
        assert np.all(np.hypot(s.x_true_mm, s.y_true_mm) <= FOCAL_MM * math.tan(math.radians(FOV_DEG)))


def test_measured_vectors_agree_with_truth_0p02_deg_across(random_samples):
    """Roll removed, the angular error of each star per image axis is the seed's 0.02 deg.

    Off axis by theta, a centroid error s (mm, per axis) moves the unit vector [x, y, f]/|.| by
    E|du|^2 = s^2 cos^2(theta) (1 + cos^2(theta)) / f^2 (2 s^2/f^2 at the centre): we normalise by
    that geometric factor and compare with tan(0.02 deg) per axis."""
    m, samples = random_samples
    num, den = 0.0, 0.0
    for dcm, s in samples:
        x = np.array(s.x_raw) * LSB_MM
        y = np.array(s.y_raw) * LSB_MM
        # remove this sample's roll (least squares about the image centre)
        xt, yt = s.x_true_mm, s.y_true_mm
        roll = np.sum(xt * y - yt * x) / np.sum(xt * xt + yt * yt)
        c, sn = math.cos(-roll), math.sin(-roll)
        x, y = c * x - sn * y, sn * x + c * y
        u_meas = centroid_to_body_vector(x, y, FOCAL_MM, m.m_sb)
        for k, sid in enumerate(s.star_ids):
            u_true = dcm @ direction_eci(sid)
            cos_t = float(u_true @ m.boresight_sbc)
            du = u_meas[k] - u_true
            num += float(du @ du)
            den += cos_t ** 2 * (1 + cos_t ** 2)
    # 3 unknown-roll fits use up one degree of freedom out of six per sample
    per_axis_deg = math.degrees(math.atan(math.sqrt(num / den * 6 / 5)))
    assert per_axis_deg == pytest.approx(ACROSS_SIGMA_DEG, rel=0.04)


def _fitted_rolls(samples):
    """Image rotation fitted per sample, and the part the centroid noise alone gives it:
    var = roll_sigma^2 + sigma_c^2 / sum(r^2)."""
    rolls, centroid_var = [], []
    for _, s in samples:
        x = np.array(s.x_raw) * LSB_MM
        y = np.array(s.y_raw) * LSB_MM
        xt, yt = s.x_true_mm, s.y_true_mm
        r2 = np.sum(xt * xt + yt * yt)
        rolls.append(np.sum(xt * y - yt * x) / r2)
        centroid_var.append(CENTROID_SIGMA_MM ** 2 / r2)
    return np.array(rolls), np.array(centroid_var)


def test_roll_error_is_what_the_star_geometry_gives(random_samples):
    _, samples = random_samples
    rolls, centroid_var = _fitted_rolls(samples)
    assert np.mean(rolls ** 2) == pytest.approx(np.mean(centroid_var), rel=0.06)
    assert abs(np.degrees(rolls.mean())) < 0.01
    assert math.degrees(np.std(rolls)) > 1.5 * ACROSS_SIGMA_DEG          # the roll is the weak axis


def test_an_extra_common_roll_adds_in_quadrature(random_dcm):
    p = StarTrackerParams(roll_sigma_deg=0.1)
    m = model(p)
    rng_att, rng = np.random.default_rng(7), np.random.default_rng(8)
    samples = [(None, m.sample(Truth(dcm_bi=random_dcm(rng_att)), rng)) for _ in range(1500)]
    rolls, centroid_var = _fitted_rolls(samples)
    assert math.degrees(math.sqrt(np.mean(rolls ** 2) - np.mean(centroid_var))) == pytest.approx(0.1, rel=0.06)


def test_spread_choice_widens_the_triad():
    rng = np.random.default_rng(3)
    bores = [v / np.linalg.norm(v) for v in rng.standard_normal((300, 3))]
    spreads = {}
    for choice in ("brightest", "spread"):
        m = model(StarTrackerParams(star_choice=choice))
        total = 0.0
        for b in bores:
            d = m.stars.directions_eci[m.choose_stars(b)]
            p = d - np.outer(d @ b, b)
            total += float(((p - p.mean(axis=0)) ** 2).sum())
        spreads[choice] = total / len(bores)
    # the roll variance goes about as 1 / spread (1.9x measured here; 235 -> 141 arcsec 1 sigma in a
    # full attitude solution)
    assert spreads["spread"] > 1.6 * spreads["brightest"]


def svd_attitude(body, ref):
    """Wahba's problem by SVD (Markley 1988), equal weights: A with body ~ A ref."""
    b = sum(np.outer(bi, ri) for bi, ri in zip(body, ref))
    u, _, vt = np.linalg.svd(b)
    d = np.linalg.det(u) * np.linalg.det(vt)
    return u @ np.diag([1.0, 1.0, d]) @ vt


def test_solved_attitude_error_matches_the_star_geometry(random_samples):
    """Attitude from the three frames vs truth: the cross-boresight error is what the centroid noise
    predicts through the star geometry (equal-weight Wahba: F^-1 [sum w_i (I - b_i b_i^T)] F^-1
    sigma^2, F = sum(I - b_i b_i^T)); around the boresight too, where it is the weak axis."""
    m, samples = random_samples
    err_s, pred = [], []
    sig_rad = math.atan(CENTROID_SIGMA_MM / FOCAL_MM)
    for dcm, s in samples:
        x = np.array(s.x_raw) * LSB_MM
        y = np.array(s.y_raw) * LSB_MM
        body = centroid_to_body_vector(x, y, FOCAL_MM, m.m_sb)
        ref = [direction_eci(i) for i in s.star_ids]
        a = svd_attitude(body, ref)
        e = a @ dcm.T                                    # error rotation, body frame: I - [phi x]
        phi = 0.5 * np.array([e[1, 2] - e[2, 1], e[2, 0] - e[0, 2], e[0, 1] - e[1, 0]])
        err_s.append(m.m_sb @ phi)
        bs = [dcm @ r for r in ref]
        cos2 = [float(b @ m.boresight_sbc) ** 2 for b in bs]
        w = [c * (1 + c) / 2 for c in cos2]                # per-star variance factor (see above)
        f = sum(np.eye(3) - np.outer(b, b) for b in bs)
        f_inv = np.linalg.inv(f)
        cov = f_inv @ sum(wi * (np.eye(3) - np.outer(b, b)) for wi, b in zip(w, bs)) @ f_inv
        pred.append(m.m_sb @ cov @ m.m_sb.T * sig_rad ** 2)
    err_s = np.array(err_s)
    pred = np.array(pred)
    cross_rms = math.sqrt(np.mean(err_s[:, 0] ** 2 + err_s[:, 1] ** 2) / 2)
    cross_pred = math.sqrt(np.mean(pred[:, 0, 0] + pred[:, 1, 1]) / 2)
    assert cross_rms == pytest.approx(cross_pred, rel=0.05)
    # three stars average the noise (0.02/sqrt3 deg per axis at best, less cos^2 off axis) but share
    # the cross-boresight with the weakly determined roll: between that and one star's 0.02 deg
    assert 0.85 * ACROSS_SIGMA_DEG / math.sqrt(3) < math.degrees(cross_rms) < ACROSS_SIGMA_DEG
    roll_rms = math.sqrt(np.mean(err_s[:, 2] ** 2))
    roll_pred = math.sqrt(math.radians(ROLL_SIGMA_DEG) ** 2 + np.mean(pred[:, 2, 2]))
    assert roll_rms == pytest.approx(roll_pred, rel=0.06)
    assert roll_rms > 1.5 * cross_rms


def test_quantisation_is_the_dbc_lsb_and_saturates(random_dcm):
    p = StarTrackerParams()
    m = model(p)
    s = m.sample(Truth(), np.random.default_rng(1))
    assert s.x_raw == tuple(round(v / LSB_MM) for v in s.x_mm)
    assert s.y_raw == tuple(round(v / LSB_MM) for v in s.y_mm)
    # a longer lens puts stars beyond the +-3.2767 mm field: the raw value saturates
    long_lens = model(StarTrackerParams(focal_length_mm=20.0))
    rng = np.random.default_rng(5)
    seen = False
    for _ in range(200):
        s = long_lens.sample(Truth(dcm_bi=random_dcm(rng)), rng)
        for v, raw in zip(np.concatenate([s.x_mm, s.y_mm]), s.x_raw + s.y_raw):
            assert -32768 <= raw <= 32767
            if abs(v) > 3.2767:
                seen = True
                assert raw == (32767 if v > 0 else -32768)
    assert seen


# ---------------------------------------------------------------- exclusions

def sunlit_time(world, min_sun_zenith_cos=0.5):
    for t in np.arange(0.0, world.period_s, 30.0):
        st = world.snapshot(float(t))
        zenith = st.r_eci_m / np.linalg.norm(st.r_eci_m)
        if st.sunlit_fraction == 1.0 and float(st.sun_eci @ zenith) > min_sun_zenith_cos:
            return st
    raise AssertionError("no sunlit high-Sun time on the orbit")


def truth_pointing(st, boresight_eci, rate_rad_s=0.0):
    return Truth(t_s=st.t_s, dcm_bi=dcm_pointing(boresight_eci), world=st,
                 w_bi_sbc=np.array([rate_rad_s, 0.0, 0.0]))


@pytest.mark.parametrize("offset_deg, reason", [(0.0, EXCLUDED_SUN), (25.0, EXCLUDED_SUN),
                                                (FOV_DEG + SUN_MARGIN_DEG - 0.5, EXCLUDED_SUN),
                                                (FOV_DEG + SUN_MARGIN_DEG + 0.5, None), (60.0, None)])
def test_sun_in_or_near_the_fov_is_excluded(world, offset_deg, reason, angle_deg):
    st = sunlit_time(world)
    zenith = st.r_eci_m / np.linalg.norm(st.r_eci_m)
    axis = np.cross(st.sun_eci, zenith)                       # tilt the boresight from the Sun to zenith
    b = rot_about(axis, math.radians(offset_deg), st.sun_eci)
    assert angle_deg(b, -zenith) > 100.0                      # the Earth is far from the FOV
    s = model().sample(truth_pointing(st, b), np.random.default_rng(0))
    assert s.reason == reason and s.valid == (reason is None)


def test_eclipsed_sun_does_not_exclude(world):
    st = sunlit_time(world)
    dark = dataclasses.replace(st, sunlit_fraction=0.0, eclipse=True)
    s = model().sample(truth_pointing(dark, st.sun_eci), np.random.default_rng(0))
    assert s.valid


@pytest.mark.parametrize("offset_deg, reason", [(0.0, EXCLUDED_EARTH), (60.0, EXCLUDED_EARTH),
                                                (-0.5, EXCLUDED_EARTH), (+0.5, None)])
def test_earth_disc_near_the_fov_is_excluded(world, offset_deg, reason, angle_deg):
    """Excluded while angle(boresight, nadir) < asin(R_E/|r|) + FOV + margin (offset relative to it)."""
    st = dataclasses.replace(world.snapshot(1000.0), sunlit_fraction=0.0)    # Sun out of the way
    r = np.linalg.norm(st.r_eci_m)
    nadir = -st.r_eci_m / r
    limit = math.degrees(math.asin(R_EARTH_M / r)) + FOV_DEG + EARTH_MARGIN_DEG
    angle = offset_deg if offset_deg in (0.0, 60.0) else limit + offset_deg
    b = rot_about(np.cross(st.r_eci_m, st.v_eci_m_s), math.radians(angle), nadir)
    assert angle_deg(b, nadir) == pytest.approx(angle, abs=1e-6)
    s = model().sample(truth_pointing(st, b), np.random.default_rng(0))
    assert s.reason == reason and s.valid == (reason is None)


@pytest.mark.parametrize("rate_deg_s, reason", [(MAX_RATE_DEG_S * 0.99, None), (MAX_RATE_DEG_S * 1.01, EXCLUDED_RATE),
                                                (5.0, EXCLUDED_RATE)])
def test_high_rate_is_excluded(rate_deg_s, reason):
    truth = Truth(w_bi_sbc=np.array([0.6, -0.48, 0.64]) * math.radians(rate_deg_s))   # |.| = rate
    s = model().sample(truth, np.random.default_rng(0))
    assert s.reason == reason and s.valid == (reason is None)


@pytest.mark.parametrize("roll_deg", [0.0, 30.0, -30.0])
def test_nominal_mounting_keeps_sun_and_earth_out_over_an_orbit(world, roll_deg):
    """Seed: in the nominal attitude (SBC = ORC) the tracker looks 45 deg up from orbit +Y, and
    neither the Sun nor the Earth enters the FOV, even with a 30 deg roll offset."""
    m = model()
    rng = np.random.default_rng(1)
    valid, n = 0, 0
    for t in np.arange(0.0, world.period_s, 60.0):
        st = world.snapshot(float(t))
        dcm_bi = roll_frame(math.radians(roll_deg)) @ st.dcm_eci_to_orc
        truth = Truth(t_s=st.t_s, dcm_bi=dcm_bi, world=st,
                      w_bi_sbc=dcm_bi @ (st.dcm_eci_to_orc.T @ np.array([0.0, -st.orbit_rate_rad_s, 0.0])))
        if roll_deg == 0.0 and t == 0.0:
            b_orc = st.dcm_eci_to_orc @ (dcm_bi.T @ BORESIGHT_SBC)
            assert np.allclose(b_orc, [0.0, math.cos(math.radians(45)), -math.sin(math.radians(45))])
        valid += m.sample(truth, rng).valid
        n += 1
    assert valid == n


def test_rolling_60_deg_towards_the_earth_excludes(world):
    m = model()
    rng = np.random.default_rng(1)
    for t in np.arange(0.0, world.period_s, 600.0):
        st = world.snapshot(float(t))
        truth = Truth(dcm_bi=roll_frame(math.radians(60.0)) @ st.dcm_eci_to_orc, world=st)
        assert m.sample(truth, rng).reason == EXCLUDED_EARTH


# ---------------------------------------------------------------- the CAN node

def run_node(catalogue, truth, ticks, period=200, phase=0, seed=1, params=StarTrackerParams()):
    node = StarTrackerNode(catalogue, params, truth, np.random.default_rng(seed), period, phase)
    frames = []
    for tick in ticks:
        sent = []
        node.on_sync(tick, sent.append)
        frames.append((tick, sent))
    return node, frames


def test_node_frames_decode_to_the_sample(catalogue, random_dcm, angle_deg):
    truth = Truth(dcm_bi=random_dcm(np.random.default_rng(4)))
    node, frames = run_node(catalogue, truth, [1], period=1)
    (_, sent), = frames
    ids = {catalogue[n].frame_id: n for n in ("STR_STAR1", "STR_STAR2", "STR_STAR3")}
    assert [ids[m.arbitration_id] for m in sent] == ["STR_STAR1", "STR_STAR2", "STR_STAR3"]
    s = node.last_sample
    m_sb = sensor_from_body(BORESIGHT_SBC)
    for k, msg in enumerate(sent):
        name = ids[msg.arbitration_id]
        star_id, valid, x_raw, y_raw, counter = catalogue[name].unpack(msg.data)
        assert catalogue[name].decode(msg.data) == (star_id, valid, x_raw, y_raw, counter)  # CRC good
        assert (star_id, valid, x_raw, y_raw, counter) == (s.star_ids[k], 1, s.x_raw[k], s.y_raw[k], 1)
        # what the flight software does: raw -> mm -> body vector, vs the catalogue direction in body
        u = centroid_to_body_vector(x_raw * LSB_MM, y_raw * LSB_MM, FOCAL_MM, m_sb)
        assert angle_deg(u, truth.dcm_bi @ direction_eci(star_id)) < 6 * ACROSS_SIGMA_DEG
    phys = catalogue.db.decode_message("STR_STAR1", bytes(sent[0].data))
    assert phys["STAR_ID"] == s.star_ids[0] and phys["VALID"] == "valid"
    assert phys["X"] == pytest.approx(s.x_raw[0] * LSB_MM) and phys["Y"] == pytest.approx(s.y_raw[0] * LSB_MM)


def test_node_period_phase_and_heartbeat(catalogue):
    node, frames = run_node(catalogue, Truth(), range(0, 1001), period=200, phase=7)
    star_ids = {catalogue[n].frame_id for n in ("STR_STAR1", "STR_STAR2", "STR_STAR3")}
    hb_id = catalogue["HB_STR"].frame_id
    sample_ticks = [t for t, sent in frames if any(m.arbitration_id in star_ids for m in sent)]
    hb_ticks = [t for t, sent in frames if any(m.arbitration_id == hb_id for m in sent)]
    assert sample_ticks == [7, 207, 407, 607, 807]
    assert hb_ticks == [0, 200, 400, 600, 800, 1000]
    for t, sent in frames:
        for m in sent:
            if m.arbitration_id == hb_id:
                state, _counter = catalogue["HB_STR"].unpack(m.data)
                assert state == 5
    counters = [catalogue["STR_STAR2"].unpack(m.data)[-1] for _, sent in frames for m in sent
                if m.arbitration_id == catalogue["STR_STAR2"].frame_id]
    assert counters == [1, 2, 3, 4, 5]                       # alive counter per frame
    assert node.samples == 5 and node.valid_samples == 5
    assert node.subscriptions() == {} and node.name == "STR"


def test_node_without_solution_sends_three_invalid_frames(catalogue):
    truth = Truth(w_bi_sbc=np.array([0.0, 0.0, math.radians(2.0)]))    # a 2 deg/s slew
    node, frames = run_node(catalogue, truth, [0], period=1)
    (_, sent), = frames
    star = [m for m in sent if m.arbitration_id != catalogue["HB_STR"].frame_id]
    assert len(star) == 3
    for msg, name in zip(star, ("STR_STAR1", "STR_STAR2", "STR_STAR3")):
        assert catalogue[name].unpack(msg.data)[:4] == (0, 0, 0, 0)
        assert catalogue.db.decode_message(name, bytes(msg.data))["VALID"] == "invalid"
    assert node.invalid_reasons == {EXCLUDED_RATE: 1}


def test_node_is_reproducible_from_its_seed(catalogue, random_dcm):
    truth = Truth(dcm_bi=random_dcm(np.random.default_rng(8)))
    a = [bytes(m.data) for _, s in run_node(catalogue, truth, range(50), period=5, seed=3)[1] for m in s]
    b = [bytes(m.data) for _, s in run_node(catalogue, truth, range(50), period=5, seed=3)[1] for m in s]
    c = [bytes(m.data) for _, s in run_node(catalogue, truth, range(50), period=5, seed=4)[1] for m in s]
    assert a == b and a != c


# ---------------------------------------------------------------- bad parameters

NAN = float("nan")


@pytest.mark.parametrize("field, value", [
    ("focal_length_mm", 0.0), ("focal_length_mm", NAN), ("focal_length_mm", -6.28), ("focal_length_mm", "6.28"),
    ("across_sigma_deg", -0.01), ("across_sigma_deg", NAN), ("pixel_pitch_mm", 0.0),
    ("fov_radius_deg", 0.0), ("fov_radius_deg", 95.0), ("fov_radius_deg", NAN),
    ("roll_sigma_deg", -1.0), ("roll_sigma_deg", float("inf")), ("sun_margin_deg", -1.0),
    ("sun_margin_deg", NAN), ("earth_margin_deg", -5.0), ("earth_margin_deg", NAN),
    ("max_rate_deg_s", 0.0), ("max_rate_deg_s", NAN), ("min_star_separation_deg", -1.0),
    ("stars_used", 0), ("stars_used", 4), ("stars_used", 3.0), ("stars_used", True),
    ("boresight_sbc", (0.0, 0.0, 0.0)), ("boresight_sbc", (0.0, NAN, 1.0)), ("boresight_sbc", (1.0, 0.0)),
    ("boresight_sbc", "up"),
])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        StarTrackerParams(**{field: value})


@pytest.mark.parametrize("kwargs, field", [
    ({"period_ticks": 0}, "period_ticks"), ({"period_ticks": 2.5}, "period_ticks"),
    ({"phase_ticks": 200}, "phase_ticks"), ({"phase_ticks": -1}, "phase_ticks"),
    ({"rng": 42}, "rng"), ({"params": {}}, "params"), ({"heartbeat_ticks": 0}, "heartbeat_ticks"),
])
def test_bad_node_arguments_name_the_field(catalogue, kwargs, field):
    args = {"params": StarTrackerParams(), "truth": Truth(), "rng": np.random.default_rng(0),
            "period_ticks": 200, **kwargs}
    with pytest.raises(ValueError, match=field):
        StarTrackerNode(catalogue, **args)
