"""Coarse sun sensor emulator against the seed: cosine photodiodes on six facets, maximum error of
the reconstructed sun vector about 9 deg, no output in eclipse; the node through the bus."""
from types import SimpleNamespace

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from plant.devices.css import CssNode, CssParams, measure_readings, readings_to_raw
from plant.truth import Truth

SEED_MAX_ERROR_DEG = 9.0       # thesis 4.4.2
THREE_SIGMA_PROB = 0.9973      # "maximum" read as the 3-sigma probability (as 0.5 / 1.5 uT for the magnetometer)
N = 20_000


def reconstruct(raw):
    """The standard reconstruction: [I_PX - I_MX, I_PY - I_MY, I_PZ - I_MZ], normalised."""
    i = np.asarray(raw, dtype=float) / 255.0
    v = np.array([i[0] - i[1], i[2] - i[3], i[4] - i[5]])
    return v / np.linalg.norm(v)


def test_worst_case_reconstruction_error_is_about_9_deg(angle_deg):
    rng = np.random.default_rng(2024)
    dirs = rng.standard_normal((N, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)          # attitudes uniform over the sphere
    p = CssParams()
    err = np.array([angle_deg(reconstruct(readings_to_raw(measure_readings(p, s, 1.0, rng))), s) for s in dirs])
    worst = np.quantile(err, THREE_SIGMA_PROB)
    assert worst == pytest.approx(SEED_MAX_ERROR_DEG, abs=0.6)
    assert np.median(err) < SEED_MAX_ERROR_DEG / 2                 # a coarse sensor, not a broken one


def test_noiseless_readings_are_cosines_and_reconstruct_exactly(angle_deg):
    p = CssParams(noise_sigma=0.0)
    s = np.array([0.6, 0.0, -0.8])
    r = measure_readings(p, s, 1.0, np.random.default_rng(0))
    assert r == pytest.approx([0.6, 0.0, 0.0, 0.0, 0.0, 0.8])
    assert angle_deg(reconstruct(readings_to_raw(r)), s) < 0.5


def test_lit_diode_noise_is_zero_mean_with_the_parameter_sigma():
    p = CssParams()
    rng = np.random.default_rng(7)
    s = np.array([0.6, 0.0, 0.8])
    r = np.array([measure_readings(p, s, 1.0, rng) for _ in range(N)])
    lit = r[:, [0, 4]] - [0.6, 0.8]
    assert np.all(np.abs(lit.mean(axis=0)) < 4 * p.noise_sigma / np.sqrt(N))
    assert lit.std(axis=0) == pytest.approx([p.noise_sigma] * 2, rel=0.03)
    # a dark diode reads clipped noise: mean sigma / sqrt(2 pi), never negative
    dark = r[:, [1, 2, 3, 5]]
    assert dark.min() == 0.0
    assert dark.mean() == pytest.approx(p.noise_sigma / np.sqrt(2 * np.pi), rel=0.03)


def test_no_output_in_eclipse_and_scaling_in_penumbra():
    p = CssParams(noise_sigma=0.0)
    s = np.array([0.0, -0.6, 0.8])
    assert np.all(measure_readings(p, s, 0.0, np.random.default_rng(0)) == 0.0)
    assert np.all(measure_readings(CssParams(), s, 0.0, np.random.default_rng(0)) == 0.0)
    r = measure_readings(p, s, 0.4, np.random.default_rng(0))
    assert r == pytest.approx([0.0, 0.0, 0.0, 0.24, 0.32, 0.0])
    rng = np.random.default_rng(9)
    mean = np.mean([measure_readings(CssParams(), s, 0.5, rng) for _ in range(5000)], axis=0)
    assert mean[[3, 4]] == pytest.approx([0.3, 0.4], abs=0.003)


def test_readings_quantise_to_8_bits_and_saturate():
    assert readings_to_raw([0.0, 0.4, 1.0, 1.3, -0.2, 0.999]) == (0, 102, 255, 255, 0, 255)
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, 1000)
    assert np.max(np.abs(np.array(readings_to_raw(x)) / 255 - x)) <= 0.5 / 255 + 1e-12


def test_albedo_lights_nadir_facing_diodes_when_enabled():
    # nadir along +Z body, Sun 60 deg from the local zenith: sub-satellite cos = 0.5
    s = np.array([np.sin(np.radians(60)), 0.0, -0.5])
    on = measure_readings(CssParams(noise_sigma=0.0, albedo_enabled=True), s, 1.0, np.random.default_rng(0),
                          nadir_sbc=(0.0, 0.0, 1.0), subsatellite_sun_cos=0.5)
    off = measure_readings(CssParams(noise_sigma=0.0), s, 1.0, np.random.default_rng(0),
                           nadir_sbc=(0.0, 0.0, 1.0), subsatellite_sun_cos=0.5)
    assert on == pytest.approx([0.866025, 0.0, 0.0, 0.0, 0.3 * 0.5, 0.5], abs=1e-6)
    assert off == pytest.approx([0.866025, 0.0, 0.0, 0.0, 0.0, 0.5], abs=1e-6)
    night = measure_readings(CssParams(noise_sigma=0.0, albedo_enabled=True), s, 1.0, np.random.default_rng(0),
                             nadir_sbc=(0.0, 0.0, 1.0), subsatellite_sun_cos=-0.3)
    assert night[4] == 0.0


@pytest.mark.parametrize("kwargs, field", [
    ({"noise_sigma": float("nan")}, "noise_sigma"),
    ({"noise_sigma": -0.01}, "noise_sigma"),
    ({"albedo_enabled": "yes"}, "albedo_enabled"),
    ({"albedo_fraction": 1.5}, "albedo_fraction"),
    ({"albedo_fraction": float("nan")}, "albedo_fraction"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CssParams(**kwargs)


# --- the node through the bus ------------------------------------------------------------------

def make_truth(sun_eci=(0.6, 0.0, 0.8), sunlit=1.0, r_eci=(0.0, 0.0, -6_878e3), dcm=np.eye(3)):
    world = SimpleNamespace(sun_eci=np.array(sun_eci), sunlit_fraction=sunlit, r_eci_m=np.array(r_eci),
                            b_eci_nt=np.zeros(3))
    return Truth(dcm_bi=np.array(dcm), world=world)


def test_node_sends_readings_on_its_period_and_phase(scheduled_data):
    cat = default_catalogue()
    node = CssNode(cat, CssParams(noise_sigma=0.0), make_truth(), np.random.default_rng(1),
                   period_ticks=20, phase_ticks=3)
    assert node.name == "CSS" and node.subscriptions() == {}
    data, spec = scheduled_data(node, "CSS_DATA"), cat["CSS_DATA"]
    assert [t for t, _ in data] == list(range(3, 401, 20))
    for k, (_, m) in enumerate(data):
        assert not isinstance(spec.decode(bytes(m.data)), int)
        fields = spec.unpack(m.data)
        assert fields[:7] == (153, 0, 0, 0, 204, 0, 1)               # 0.6 and 0.8 of 255
        assert fields[7] == (k + 1) % 16
    phys = cat.db.decode_message("CSS_DATA", bytes(data[0][1].data))
    assert phys["I_PX"] == pytest.approx(0.6) and phys["I_PZ"] == pytest.approx(0.8) and phys["VALID"] == "valid"


def test_node_rotates_the_sun_into_body_axes():
    cat = default_catalogue()
    dcm = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])     # s_sbc = (s_y, -s_x, s_z)
    node = CssNode(cat, CssParams(noise_sigma=0.0), make_truth(dcm=dcm), np.random.default_rng(1), 1)
    sent = []
    node.on_sync(1, sent.append)
    assert cat["CSS_DATA"].unpack(sent[0].data)[:7] == (0, 0, 0, 153, 204, 0, 1)


def test_node_is_invalid_in_eclipse_and_scales_in_penumbra():
    cat = default_catalogue()
    truth = make_truth(sunlit=0.0)
    node = CssNode(cat, CssParams(), truth, np.random.default_rng(1), 1)
    sent = []
    node.on_sync(1, sent.append)
    truth.world.sunlit_fraction = 0.5
    node.on_sync(2, sent.append)
    assert cat["CSS_DATA"].unpack(sent[0].data)[:7] == (0, 0, 0, 0, 0, 0, 0)
    assert cat["CSS_DATA"].unpack(sent[1].data)[6] == 1


def test_node_albedo_uses_the_orbit_geometry():
    cat = default_catalogue()
    s = (np.sin(np.radians(60)), 0.0, -0.5)             # r_hat = -Z eci, so nadir is +Z body, cos = 0.5
    node = CssNode(cat, CssParams(noise_sigma=0.0, albedo_enabled=True), make_truth(sun_eci=s),
                   np.random.default_rng(1), 1)
    sent = []
    node.on_sync(1, sent.append)
    assert cat["CSS_DATA"].unpack(sent[0].data)[:7] == (221, 0, 0, 0, 38, 128, 1)   # 0.866, 0.15, 0.5


def test_node_is_reproducible_from_its_generator(run_sync):
    cat = default_catalogue()

    def frames(seed):
        node = CssNode(cat, CssParams(), make_truth(), np.random.default_rng(seed), 1)
        return [bytes(m.data) for _, m in run_sync(node, range(1, 50))]

    assert frames(5) == frames(5) and frames(5) != frames(6)


@pytest.mark.parametrize("kwargs, field", [
    ({"period_ticks": 0}, "period_ticks"),
    ({"period_ticks": 10, "phase_ticks": 12}, "phase_ticks"),
])
def test_bad_node_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CssNode(default_catalogue(), CssParams(), make_truth(), np.random.default_rng(0), **kwargs)
