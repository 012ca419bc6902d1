"""OBC sensor drivers (flightsw/drivers/magnetometer, css, fss, star_tracker): frames in, engineering
values, validity, timing, staleness; the plant's device nodes provide realistic frames."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from bus.star_catalogue import default_star_catalogue
from flightsw.drivers.css import CssDriver
from flightsw.drivers.fss import FssDriver, sigma_deg_for_incidence
from flightsw.drivers.magnetometer import MagnetometerDriver, in_coil_free_window
from bus.star_tracker_frame import sensor_from_body
from flightsw.drivers.star_tracker import FRAMES as STAR_FRAMES, StarTrackerDriver
from plant.devices.css import CssNode, CssParams
from plant.devices.fss import FssNode, FssParams
from plant.devices.magnetometer import MagnetometerNode, MagnetometerParams
from plant.devices.star_tracker import StarTrackerNode, StarTrackerParams
from plant.truth import Truth

MAG_LSB_NT = 5.0                 # bus/adcs.dbc MAG_DATA
CSS_LSB = 1.0 / 255.0
FSS_LSB = 1.0 / 30000.0
STR_LSB_MM = 1e-4
FOCAL_MM = 6.28
DEG = math.pi / 180.0


def deliver(catalogue, driver, frames):
    """Hand plant frames to the driver's handlers as a NodeHost would (decoded raw fields)."""
    subs = driver.subscriptions()
    for msg in frames:
        spec = catalogue.by_id[msg.arbitration_id]
        if spec.name in subs:
            fields = spec.decode(bytes(msg.data))
            assert not isinstance(fields, int)
            subs[spec.name](fields)


def run_tick(catalogue, tick, device, driver):
    """One SYNC: the device samples and sends; the OBC runs tick; then the frames arrive."""
    out = []
    device.on_sync(tick, out.append)
    driver.on_sync(tick, lambda m: None)
    deliver(catalogue, driver, out)


# --- magnetometer -----------------------------------------------------------------------
def mag_fields(catalogue, bx, by, bz, valid=1, counter=1):
    spec = catalogue["MAG_DATA"]
    return spec.unpack(spec.message(bx, by, bz, valid, counter).data)


def test_repeated_valid_samples_are_counted_for_the_frozen_check(catalogue):
    drv = MagnetometerDriver(catalogue)
    handler = drv.subscriptions()["MAG_DATA"]
    for counter in range(1, 6):
        handler(mag_fields(catalogue, 4000, -2000, 6000, counter=counter))
    assert drv.repeats == 4
    handler(mag_fields(catalogue, 4000, -2000, 6000, valid=0, counter=6))    # invalid: not a sample
    assert drv.repeats == 4
    handler(mag_fields(catalogue, 4001, -2000, 6000, counter=7))
    assert drv.repeats == 0


def test_mag_frame_to_field_and_timing(catalogue):
    drv = MagnetometerDriver(catalogue)
    handler = drv.subscriptions()["MAG_DATA"]
    assert drv.stale() and not drv.valid and drv.b_sbc_nt is None
    drv.on_sync(160, None)
    handler(mag_fields(catalogue, 4000, -2000, 6000))
    assert drv.b_sbc_nt.tolist() == [4000 * MAG_LSB_NT, -2000 * MAG_LSB_NT, 6000 * MAG_LSB_NT]
    assert drv.sample.sample_tick == 160 and drv.sample.arrival_tick == 161 and drv.last_tick == 161
    drv.on_sync(161, None)
    assert drv.valid and not drv.stale() and drv.age_ticks() == 1
    drv.on_sync(161 + 60, None)
    assert not drv.stale()
    drv.on_sync(161 + 61, None)
    assert drv.stale() and not drv.valid and drv.age_ticks() == 62


def test_mag_clean_window(catalogue):
    drv = MagnetometerDriver(catalogue)
    handler = drv.subscriptions()["MAG_DATA"]
    clean = {}
    for k, tick in enumerate(range(0, 400, 20)):
        drv.on_sync(tick, None)
        handler(mag_fields(catalogue, 1000 + tick, 0, 0, counter=k % 16))
        clean[tick] = drv.clean()
        if tick == 200:                      # the sample at 200 is not clean, the one at 180 is kept
            assert drv.clean_sample.sample_tick == 180 and drv.sample.sample_tick == 200
    assert [t for t, c in clean.items() if c] == [160, 180, 360, 380]
    assert drv.clean(period_ticks=100, window_start_ticks=50)         # sample 380: 380 % 100 = 80
    assert not drv.clean(window_start_ticks=190)
    assert in_coil_free_window(199) and not in_coil_free_window(200) and not in_coil_free_window(159)
    with pytest.raises(ValueError, match="window_start_ticks"):
        drv.clean(window_start_ticks=200)


def test_mag_invalid_and_absurd_samples_are_flagged_and_counted(catalogue):
    drv = MagnetometerDriver(catalogue)
    handler = drv.subscriptions()["MAG_DATA"]
    drv.on_sync(0, None)
    handler(mag_fields(catalogue, 4000, 0, 0))
    good = drv.sample
    for fields in (mag_fields(catalogue, 4000, 0, 0, valid=0),           # sensor says invalid
                   mag_fields(catalogue, 0, 0, 0),                       # all zero
                   mag_fields(catalogue, 20001, 0, 0),                   # 100,005 nT
                   (float("nan"), 0, 0, 1, 3)):                          # NaN (any transport)
        handler(fields)
        assert not drv.latest_valid and not drv.valid and drv.sample is good
    assert (drv.not_valid, drv.absurd, drv.frames) == (1, 3, 5)
    handler(mag_fields(catalogue, 20000, 0, 0))                          # exactly 100,000 nT is accepted
    assert drv.valid and drv.b_sbc_nt[0] == 100000.0


def test_mag_driver_reconstructs_the_plant_field(catalogue, random_dcm):
    b_eci = np.array([12000.0, -25000.0, 31000.0])
    truth = Truth(world=SimpleNamespace(b_eci_nt=b_eci))
    truth.dcm_bi = random_dcm(np.random.default_rng(3))
    node = MagnetometerNode(catalogue, MagnetometerParams(noise_sigma_nt=0.0), truth,
                            np.random.default_rng(0), period_ticks=20)
    drv = MagnetometerDriver(catalogue)
    for tick in range(0, 200):
        run_tick(catalogue, tick, node, drv)
    assert drv.sample.sample_tick == 180 and drv.clean()
    assert np.abs(drv.b_sbc_nt - truth.dcm_bi @ b_eci).max() <= MAG_LSB_NT / 2


def test_mag_bad_parameters_name_the_field(catalogue):
    for kwargs, name in (({"stale_ticks": 0}, "stale_ticks"), ({"window_start_ticks": 200}, "window_start_ticks"),
                         ({"period_ticks": 1.5}, "period_ticks"), ({"max_field_nt": -1}, "max_field_nt")):
        with pytest.raises(ValueError, match=name):
            MagnetometerDriver(catalogue, **kwargs)


# --- coarse sun sensor ------------------------------------------------------------------
def css_fields(catalogue, raws, valid=1, counter=1):
    spec = catalogue["CSS_DATA"]
    return spec.unpack(spec.message(*raws, valid, counter).data)


def test_css_reconstruction_validity_and_eclipse(catalogue):
    drv = CssDriver(catalogue)
    handler = drv.subscriptions()["CSS_DATA"]
    drv.on_sync(40, None)
    handler(css_fields(catalogue, (153, 0, 0, 204, 0, 0)))              # sun (0.6, -0.8, 0)
    assert drv.valid and not drv.eclipse
    assert np.allclose(drv.sun_sbc, [0.6, -0.8, 0.0], atol=1e-12)
    assert drv.sample.readings[0] == pytest.approx(153 * CSS_LSB) and drv.sample.sample_tick == 40
    handler(css_fields(catalogue, (0,) * 6, valid=0))                   # umbra: zeros, VALID = 0
    assert drv.eclipse and not drv.valid and drv.sample.sample_tick == 40
    handler(css_fields(catalogue, (60, 0, 0, 0, 0, 0)))                # dim: sum 0.235 < 0.5
    assert drv.eclipse and not drv.valid and drv.dark == 1 and drv.not_valid == 1
    drv.on_sync(41 + 61, None)                                          # last frame arrived at 41
    assert drv.stale() and not drv.eclipse                              # no fresh data: no claim
    with pytest.raises(ValueError, match="min_sum"):
        CssDriver(catalogue, min_sum=0.0)


def test_css_driver_against_the_plant_node(catalogue, random_dcm, angle_deg):
    rng = np.random.default_rng(11)
    truth = Truth(world=SimpleNamespace(sun_eci=np.array([0.0, 0.0, 1.0]), sunlit_fraction=1.0))
    node = CssNode(catalogue, CssParams(), truth, np.random.default_rng(1), period_ticks=1)
    drv = CssDriver(catalogue)
    errors = []
    for tick in range(300):
        truth.dcm_bi = random_dcm(rng)
        run_tick(catalogue, tick, node, drv)
        assert drv.valid and drv.sample.sample_tick == tick
        errors.append(angle_deg(drv.sun_sbc, truth.dcm_bi @ truth.world.sun_eci))
    assert np.percentile(errors, 95) < 7.0 and max(errors) < 12.0      # docs/reference.md: max error ~9 deg
    truth.world.sunlit_fraction = 0.0
    run_tick(catalogue, 300, node, drv)
    assert drv.eclipse and not drv.valid


# --- fine sun sensor --------------------------------------------------------------------
def fss_fields(catalogue, s, valid=1, counter=1):
    spec = catalogue["FSS_DATA"]
    raw = [round(x * 30000) for x in s]
    return spec.unpack(spec.message(*raw, valid, counter).data)


def test_fss_vector_incidence_and_sigma_bands(catalogue, angle_deg):
    drv = FssDriver(catalogue)
    handler = drv.subscriptions()["FSS_DATA"]
    drv.on_sync(10, None)
    for beta, sigma in ((0.0, 0.1), (30.0, 0.1), (50.0, 0.3), (75.0, 0.5), (89.0, 0.5)):
        s = np.array([math.sin(beta * DEG), -math.cos(beta * DEG), 0.0])
        handler(fss_fields(catalogue, s))
        assert drv.valid and drv.sample.incidence_deg == pytest.approx(beta, abs=0.01)
        assert drv.sample.sigma_deg == sigma and drv.sample.sigma_rad == pytest.approx(sigma * DEG)
        assert angle_deg(drv.sun_sbc, s) < 0.005 and np.linalg.norm(drv.sun_sbc) == pytest.approx(1.0)
    assert drv.sample.sample_tick == 10 and drv.sample.arrival_tick == 11
    good = drv.sample
    handler(fss_fields(catalogue, [0.0, 1.0, 0.0]))                     # behind the sensor
    handler(fss_fields(catalogue, [0.0, -0.9, 0.0]))                    # |s| = 0.9: corrupt
    handler(fss_fields(catalogue, [0.0, -1.0, 0.0], valid=0))
    assert not drv.valid and drv.sample is good and (drv.rejected, drv.not_valid) == (2, 1)
    assert sigma_deg_for_incidence(40.0) == 0.1 and sigma_deg_for_incidence(90.5) is None
    with pytest.raises(ValueError, match=r"sigma_bands_deg\[1\]"):
        FssDriver(catalogue, sigma_bands_deg=((40.0, 0.1), (30.0, 0.3)))


def test_fss_driver_against_the_plant_node(catalogue, random_dcm, angle_deg):
    rng = np.random.default_rng(5)
    truth = Truth(world=SimpleNamespace(sun_eci=np.array([0.0, -1.0, 0.0]), sunlit_fraction=1.0))
    node = FssNode(catalogue, FssParams(), truth, np.random.default_rng(2), period_ticks=1)
    drv = FssDriver(catalogue)
    err_by_sigma = {0.1: [], 0.3: [], 0.5: []}
    for tick in range(600):
        truth.dcm_bi = random_dcm(rng)
        s_true = truth.dcm_bi @ truth.world.sun_eci
        run_tick(catalogue, tick, node, drv)
        beta = angle_deg(s_true, np.array([0.0, -1.0, 0.0]))
        if beta > 89.0:
            continue                                                  # band edges: noise may cross
        assert drv.valid == (beta <= 90.0) and drv.sample.sample_tick == tick
        err_by_sigma[sigma_deg_for_incidence(beta)].append(angle_deg(drv.sun_sbc, s_true))
    for sigma, errs in err_by_sigma.items():
        rms = math.sqrt(np.mean(np.square(errs)))                    # Rayleigh: RMS = sqrt(2) sigma
        assert 0.7 * math.sqrt(2) * sigma < rms < 1.3 * math.sqrt(2) * sigma, (sigma, rms, len(errs))


# --- star tracker -----------------------------------------------------------------------
def star_run(catalogue, params, dcm_bi, tick=0, driver=None):
    truth = Truth()
    truth.dcm_bi = dcm_bi
    node = StarTrackerNode(catalogue, params, truth, np.random.default_rng(tick), period_ticks=1)
    drv = driver or StarTrackerDriver(catalogue)
    run_tick(catalogue, tick, node, drv)
    return node, drv


def test_star_vectors_match_the_truth_without_noise(catalogue, random_dcm, angle_deg):
    params = StarTrackerParams(across_sigma_deg=0.0, roll_sigma_deg=0.0)
    rng = np.random.default_rng(21)
    for k in range(10):
        a_bi = random_dcm(rng)
        node, drv = star_run(catalogue, params, a_bi, tick=k)
        s = drv.sample
        assert drv.valid and s.star_ids == node.last_sample.star_ids and s.sample_tick == k
        assert np.allclose(s.ref_eci, default_star_catalogue().directions_eci[list(s.star_ids)])
        for u, r in zip(s.body_sbc, s.ref_eci):
            # quantisation: 0.05 um per axis over 6.28 mm is 1.6 arcsec
            assert angle_deg(u, a_bi @ r) * 3600 < 3.0
            assert angle_deg(u, sensor_from_body()[2]) <= 20.0 + 1e-6   # inside the 20 deg FOV


def test_star_vectors_error_matches_the_seed_sigma(catalogue, random_dcm, angle_deg):
    params = StarTrackerParams(roll_sigma_deg=0.0)                  # across-boresight noise only
    rng = np.random.default_rng(8)
    errs = []
    for k in range(100):
        a_bi = random_dcm(rng)
        _, drv = star_run(catalogue, params, a_bi, tick=k)
        errs += [angle_deg(u, a_bi @ r) for u, r in zip(drv.sample.body_sbc, drv.sample.ref_eci)]
    rms = math.sqrt(np.mean(np.square(errs)))
    # total angle of two transverse axes of 0.02 deg (cos^2 of the off-axis angle shrinks them a little)
    assert 0.8 * math.sqrt(2) * 0.02 < rms < 1.15 * math.sqrt(2) * 0.02
    assert drv.sigma_rad == pytest.approx(0.02 * DEG)


def star_fields(catalogue, slot, star_id, valid, x_raw, y_raw, counter):
    spec = catalogue[STAR_FRAMES[slot]]
    return spec.unpack(spec.message(star_id, valid, x_raw, y_raw, counter).data)


def test_star_grouping_validity_and_staleness(catalogue):
    drv = StarTrackerDriver(catalogue)
    h = [drv.subscriptions()[n] for n in STAR_FRAMES]
    drv.on_sync(100, None)
    h[0](star_fields(catalogue, 0, 5, 1, 100, 200, 3))
    h[1](star_fields(catalogue, 1, 6, 1, -100, 0, 3))
    assert drv.sample is None
    drv.on_sync(101, None)                                              # star 3 never came
    for i, sid in enumerate((7, 8, 9)):
        h[i](star_fields(catalogue, i, sid, 1, 0, 10 * i, 4))
    assert drv.incomplete == 1 and drv.valid and drv.sample.star_ids == (7, 8, 9)
    assert drv.sample.sample_tick == 101 and drv.last_tick == 102
    u = drv.sample.body_sbc[0]                                          # centroid (0, 0): the boresight
    assert np.allclose(u, sensor_from_body()[2])
    drv.on_sync(102, None)
    h[0](star_fields(catalogue, 0, 1, 1, 0, 0, 5))
    h[1](star_fields(catalogue, 1, 2, 0, 0, 0, 5))                      # one VALID = 0: no sample
    h[2](star_fields(catalogue, 2, 3, 1, 0, 0, 5))
    assert not drv.valid and drv.not_valid == 1 and drv.sample.star_ids == (7, 8, 9)
    drv.on_sync(103, None)
    for i, sid in enumerate((7, 7, 9)):                                 # duplicate id
        h[i](star_fields(catalogue, i, sid, 1, 0, 0, 6))
    drv.on_sync(104, None)
    for i, sid in enumerate((7, 4000, 9)):                              # id beyond the catalogue
        h[i](star_fields(catalogue, i, sid, 1, 0, 0, 7))
    drv.on_sync(105, None)
    for i, c in enumerate((8, 8, 9)):                                   # counters of two generations
        h[i](star_fields(catalogue, i, 10 + i, 1, 0, 0, c))
    assert drv.bad_ids == 2 and drv.incomplete == 2 and not drv.valid
    drv.on_sync(106 + 300, None)                                        # last frame arrived at 106
    assert not drv.stale()
    drv.on_sync(107 + 300, None)
    assert drv.stale()


def test_star_tracker_invalid_solution_from_the_plant(catalogue):
    params = StarTrackerParams()
    truth = Truth()
    truth.w_bi_sbc = np.array([0.0, 0.0, 2.0 * DEG])                   # 2 deg/s: excluded (rate)
    node = StarTrackerNode(catalogue, params, truth, np.random.default_rng(0), period_ticks=1)
    drv = StarTrackerDriver(catalogue)
    run_tick(catalogue, 0, node, drv)
    assert drv.samples == 1 and drv.not_valid == 1 and not drv.valid and drv.sample is None
    with pytest.raises(ValueError, match="m_sb"):
        StarTrackerDriver(catalogue, m_sb=np.eye(3) * 2)
    with pytest.raises(ValueError, match="boresight_sbc"):
        StarTrackerDriver(catalogue, boresight_sbc=(0, 0, 0))


def test_every_valid_sample_is_kept_for_the_estimator_bounded(catalogue):
    from flightsw.drivers.freshness import RECENT_SAMPLES
    drv = MagnetometerDriver(catalogue)
    handler = drv.subscriptions()["MAG_DATA"]
    for k, tick in enumerate(range(0, 2000, 20)):
        drv.on_sync(tick, None)
        handler(mag_fields(catalogue, 1000 + k, 0, 0, valid=0 if tick == 1960 else 1, counter=k % 16))
    since = drv.samples_since(1900)
    assert [s.sample_tick for s in since] == [1920, 1940, 1980]          # the invalid one is not a sample
    assert since[-1] is drv.sample
    assert len(drv.samples_since(-1)) == RECENT_SAMPLES                  # bounded, the newest kept
