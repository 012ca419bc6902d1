"""Fine sun sensor emulator against the seed: -Y facet, 180 deg FOV, sigma 0.1 / 0.3 / 0.5 deg for
incidence up to 40 / 60 / 90 deg, invalid past 90 deg and in eclipse; the node through the bus."""
from types import SimpleNamespace

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from plant.devices.fss import FssNode, FssParams, incidence_deg, measure_sun_sbc, noise_sigma_deg, sun_to_raw
from plant.truth import Truth

N = 20_000


def sun_at(beta_deg, azimuth_deg=30.0):
    """Unit body Sun vector at incidence beta from the -Y boresight."""
    b, a = np.radians(beta_deg), np.radians(azimuth_deg)
    return np.array([np.sin(b) * np.cos(a), -np.cos(b), np.sin(b) * np.sin(a)])


def tangent_errors_deg(measured, s):
    """Angular error of each measured vector along two axes transverse to s (a basis of our own)."""
    t1 = np.cross(s, [0.3, 0.5, 0.8])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(s, t1)
    along = measured @ s
    return np.degrees(np.column_stack([np.arctan2(measured @ t1, along), np.arctan2(measured @ t2, along)]))


@pytest.mark.parametrize("beta, sigma", [(20.0, 0.1), (50.0, 0.3), (75.0, 0.5)])   # seed bands
def test_noise_per_transverse_axis_matches_the_band(beta, sigma):
    rng = np.random.default_rng(int(beta))
    s = sun_at(beta)
    p = FssParams()
    m = np.array([sun_to_raw(measure_sun_sbc(p, s, 1.0, rng)) for _ in range(N)]) / 30000.0
    e = tangent_errors_deg(m, s)
    assert np.all(np.abs(e.mean(axis=0)) < 4 * sigma / np.sqrt(N))
    assert e.std(axis=0) == pytest.approx([sigma, sigma], rel=0.03)
    # total angular error is Rayleigh: mean sigma sqrt(pi / 2)
    total = np.degrees(np.arccos(np.clip(m @ s / np.linalg.norm(m, axis=1), -1, 1)))
    assert total.mean() == pytest.approx(sigma * np.sqrt(np.pi / 2), rel=0.03)
    assert np.linalg.norm(m, axis=1) == pytest.approx(np.ones(N), abs=1e-4)   # a unit vector, to the LSB


def test_band_edges_and_fov():
    p = FssParams()
    assert [noise_sigma_deg(p, b) for b in (0.0, 40.0, 40.01, 60.0, 60.01, 90.0)] == [0.1, 0.1, 0.3, 0.3, 0.5, 0.5]
    assert noise_sigma_deg(p, 90.01) is None
    rng = np.random.default_rng(0)
    assert measure_sun_sbc(p, sun_at(89.5), 1.0, rng) is not None
    assert measure_sun_sbc(p, sun_at(90.5), 1.0, rng) is None
    assert measure_sun_sbc(p, np.array([0.0, 1.0, 0.0]), 1.0, rng) is None        # Sun behind the facet
    assert incidence_deg(np.array([0.0, -1.0, 0.0])) == pytest.approx(0.0)
    assert incidence_deg(sun_at(63.0, 200.0)) == pytest.approx(63.0)


def test_invalid_in_eclipse():
    p = FssParams()
    rng = np.random.default_rng(0)
    s = sun_at(10.0)
    assert measure_sun_sbc(p, s, 0.0, rng) is None
    assert measure_sun_sbc(p, s, 0.49, rng) is None
    assert measure_sun_sbc(p, s, 0.5, rng) is not None
    assert measure_sun_sbc(FssParams(min_sunlit_fraction=0.0), s, 0.0, rng) is None   # never in umbra
    assert measure_sun_sbc(FssParams(min_sunlit_fraction=0.0), s, 0.01, rng) is not None


def test_quantisation_and_saturation():
    assert sun_to_raw([0.5, -0.866025, 1.0]) == (15000, -25981, 30000)
    assert sun_to_raw([1.00002, -1.00002, 0.0]) == (30000, -30000, 0)


@pytest.mark.parametrize("kwargs, field", [
    ({"noise_bands_deg": ((40.0, float("nan")), (90.0, 0.5))}, "noise_bands_deg"),
    ({"noise_bands_deg": ((60.0, 0.1), (40.0, 0.3))}, "noise_bands_deg"),
    ({"noise_bands_deg": ((40.0, 0.1), (95.0, 0.5))}, "noise_bands_deg"),
    ({"noise_bands_deg": ()}, "noise_bands_deg"),
    ({"min_sunlit_fraction": float("nan")}, "min_sunlit_fraction"),
    ({"min_sunlit_fraction": 1.5}, "min_sunlit_fraction"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        FssParams(**kwargs)


# --- the node through the bus ------------------------------------------------------------------

NOISELESS = FssParams(noise_bands_deg=((40.0, 0.0), (60.0, 0.0), (90.0, 0.0)))


def make_truth(sun_eci, sunlit=1.0, dcm=np.eye(3)):
    world = SimpleNamespace(sun_eci=np.array(sun_eci), sunlit_fraction=sunlit,
                            r_eci_m=np.array([6_878e3, 0.0, 0.0]), b_eci_nt=np.zeros(3))
    return Truth(dcm_bi=np.array(dcm), world=world)


def test_node_sends_the_sun_vector_on_its_period_and_phase(scheduled_data):
    cat = default_catalogue()
    s = sun_at(30.0)
    node = FssNode(cat, NOISELESS, make_truth(s), np.random.default_rng(1), period_ticks=20, phase_ticks=19)
    assert node.name == "FSS" and node.subscriptions() == {}
    data, spec = scheduled_data(node, "FSS_DATA"), cat["FSS_DATA"]
    assert [t for t, _ in data] == list(range(19, 401, 20))
    expected = tuple(int(round(c * 30000)) for c in s)
    for k, (_, m) in enumerate(data):
        assert not isinstance(spec.decode(bytes(m.data)), int)
        fields = spec.unpack(m.data)
        assert fields[:4] == (*expected, 1) and fields[4] == (k + 1) % 16
    phys = cat.db.decode_message("FSS_DATA", bytes(data[0][1].data))
    assert [phys["SX"], phys["SY"], phys["SZ"]] == pytest.approx(list(s), abs=2e-5) and phys["VALID"] == "valid"


def test_node_rotates_into_body_and_applies_the_fov():
    cat = default_catalogue()
    spec = cat["FSS_DATA"]
    dcm = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])     # s_sbc = (s_y, -s_x, s_z)
    truth = make_truth([1.0, 0.0, 0.0], dcm=dcm)                              # body -Y: incidence 0
    node = FssNode(cat, NOISELESS, truth, np.random.default_rng(1), 1)
    sent = []
    node.on_sync(1, sent.append)
    truth.world.sun_eci = np.array([-1.0, 0.0, 0.0])                          # body +Y: behind the facet
    node.on_sync(2, sent.append)
    assert spec.unpack(sent[0].data)[:4] == (0, -30000, 0, 1)
    assert spec.unpack(sent[1].data)[:4] == (0, 0, 0, 0)


def test_node_is_invalid_in_eclipse():
    cat = default_catalogue()
    truth = make_truth(sun_at(10.0), sunlit=0.0)
    node = FssNode(cat, FssParams(), truth, np.random.default_rng(1), 1)
    sent = []
    for f in (0.0, 0.3, 0.8):
        truth.world.sunlit_fraction = f
        node.on_sync(1, sent.append)
    assert [cat["FSS_DATA"].unpack(m.data)[3] for m in sent] == [0, 0, 1]
    assert cat["FSS_DATA"].unpack(sent[0].data)[:3] == (0, 0, 0)


def test_node_is_reproducible_from_its_generator(run_sync):
    cat = default_catalogue()

    def frames(seed):
        node = FssNode(cat, FssParams(), make_truth(sun_at(50.0)), np.random.default_rng(seed), 1)
        return [bytes(m.data) for _, m in run_sync(node, range(1, 50))]

    assert frames(5) == frames(5) and frames(5) != frames(6)


@pytest.mark.parametrize("kwargs, field", [
    ({"period_ticks": -2}, "period_ticks"),
    ({"period_ticks": 4, "phase_ticks": 4}, "phase_ticks"),
])
def test_bad_node_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        FssNode(default_catalogue(), FssParams(), make_truth(sun_at(0.0)), np.random.default_rng(0), **kwargs)
