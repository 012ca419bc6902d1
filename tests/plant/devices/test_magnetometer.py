"""Magnetometer emulator against the seed: 0.5 uT sigma per axis (3 sigma = 1.5 uT), 5 nT LSB,
coil leakage, VALID always; the node through the bus (MAG_DATA decoded, cantools cross-check)."""
from types import SimpleNamespace

import numpy as np
import pytest

from bus.catalogue import default_catalogue
from plant.devices.magnetometer import (MagnetometerNode, MagnetometerParams, field_to_raw,
                                        measure_field_sbc_nt)
from plant.truth import Truth

SEED_SIGMA_NT = 500.0        # thesis 4.4.1: 0.5 uT per axis
SEED_MAX_NT = 1500.0         # "maximum error about 1.5 uT" = 3 sigma
N = 20_000


def test_noise_per_axis_matches_seed_after_quantisation():
    rng = np.random.default_rng(11)
    b_true = np.array([21_000.0, -34_500.0, 41_250.0])
    p = MagnetometerParams()
    err = np.array([np.array(field_to_raw(measure_field_sbc_nt(p, b_true, (0, 0, 0), rng))) * 5.0 - b_true
                    for _ in range(N)])
    assert np.all(np.abs(err.mean(axis=0)) < 4 * SEED_SIGMA_NT / np.sqrt(N))
    assert err.std(axis=0) == pytest.approx([SEED_SIGMA_NT] * 3, rel=0.03)
    within = np.mean(np.abs(err) <= SEED_MAX_NT)            # 3 sigma: 99.73 %
    assert within == pytest.approx(0.9973, abs=0.0015)
    # axes independent
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.03)


def test_quantisation_is_nearest_5_nt_and_saturates():
    assert field_to_raw([12.4, 12.6, -12.6]) == (2, 3, -3)
    rng = np.random.default_rng(3)
    b = rng.uniform(-60_000, 80_000, size=(2000, 3))        # seed Fig. 4.1 range
    q = np.array([field_to_raw(v) for v in b]) * 5.0
    assert np.max(np.abs(q - b)) <= 2.5
    assert field_to_raw([200_000.0, -200_000.0, 163_835.0]) == (32767, -32768, 32767)
    assert field_to_raw([1e9, -1e9, 0.0]) == (32767, -32768, 0)   # saturate, never wrap


def test_coil_leakage_adds_gain_times_dipole():
    rng = np.random.default_rng(0)
    p = MagnetometerParams(noise_sigma_nt=0.0, leakage_nt_per_am2=2000.0)
    b = measure_field_sbc_nt(p, (1000.0, 2000.0, 3000.0), (1.0, -0.5, 0.25), rng)
    assert b == pytest.approx([3000.0, 1000.0, 3500.0])
    assert measure_field_sbc_nt(p, (1000.0, 2000.0, 3000.0), (0, 0, 0), rng) == pytest.approx([1000, 2000, 3000])


def test_bias_is_added():
    p = MagnetometerParams(noise_sigma_nt=0.0, bias_sbc_nt=(100.0, -250.0, 0.0))
    b = measure_field_sbc_nt(p, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), np.random.default_rng(0))
    assert b == pytest.approx([100.0, -250.0, 0.0])


@pytest.mark.parametrize("kwargs, field", [
    ({"noise_sigma_nt": float("nan")}, "noise_sigma_nt"),
    ({"noise_sigma_nt": -1.0}, "noise_sigma_nt"),
    ({"leakage_nt_per_am2": float("inf")}, "leakage_nt_per_am2"),
    ({"leakage_nt_per_am2": float("nan")}, "leakage_nt_per_am2"),
    ({"bias_sbc_nt": (0.0, 0.0)}, "bias_sbc_nt"),
    ({"bias_sbc_nt": (0.0, float("nan"), 0.0)}, "bias_sbc_nt"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MagnetometerParams(**kwargs)


# --- the node through the bus ------------------------------------------------------------------

# passive rotation of 90 deg about Z: v_sbc = (v_y, -v_x, v_z)
DCM_Z90 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def make_truth(b_eci=(10_000.0, 20_000.0, -30_000.0), dcm=DCM_Z90):
    world = SimpleNamespace(b_eci_nt=np.array(b_eci), sun_eci=np.array([1.0, 0.0, 0.0]),
                            sunlit_fraction=1.0, r_eci_m=np.array([6_878e3, 0.0, 0.0]))
    return Truth(dcm_bi=np.array(dcm), world=world)


def test_node_sends_rotated_field_on_its_period_and_phase(scheduled_data):
    cat = default_catalogue()
    truth = make_truth()
    node = MagnetometerNode(cat, MagnetometerParams(noise_sigma_nt=0.0), truth, np.random.default_rng(1),
                            period_ticks=40, phase_ticks=7)
    assert node.name == "MAG" and node.subscriptions() == {}
    data, spec = scheduled_data(node, "MAG_DATA"), cat["MAG_DATA"]
    assert [t for t, _ in data] == list(range(7, 401, 40))
    for k, (_, m) in enumerate(data):
        assert not isinstance(spec.decode(bytes(m.data)), int)          # length and CRC good
        bx, by, bz, valid, counter = spec.unpack(m.data)
        assert (bx, by, bz, valid) == (4000, -2000, -6000, 1)          # (20000, -10000, -30000) nT
        assert counter == (k + 1) % 16
    phys = cat.db.decode_message("MAG_DATA", bytes(data[0][1].data))
    assert (phys["BX"], phys["BY"], phys["BZ"], phys["VALID"]) == (20_000, -10_000, -30_000, "valid")


def test_node_adds_leakage_only_while_a_coil_is_on():
    cat = default_catalogue()
    truth = make_truth(b_eci=(0.0, 0.0, 0.0), dcm=np.eye(3))
    node = MagnetometerNode(cat, MagnetometerParams(noise_sigma_nt=0.0), truth, np.random.default_rng(1),
                            period_ticks=1)
    spec = cat["MAG_DATA"]
    sent = []
    node.on_sync(1, sent.append)
    truth.coil_dipole_sbc_am2 = np.array([0.0, 1.5, -0.2])
    node.on_sync(2, sent.append)
    truth.coil_dipole_sbc_am2 = np.zeros(3)
    node.on_sync(3, sent.append)
    raws = [spec.unpack(m.data)[:4] for m in sent]
    assert raws == [(0, 0, 0, 1), (0, 600, -80, 1), (0, 0, 0, 1)]     # 2000 nT per A m^2 / 5 nT


def test_node_field_saturates_in_the_frame():
    cat = default_catalogue()
    node = MagnetometerNode(cat, MagnetometerParams(noise_sigma_nt=0.0), make_truth((0.0, 5e5, -5e5), np.eye(3)),
                            np.random.default_rng(1), period_ticks=1)
    sent = []
    node.on_sync(1, sent.append)
    assert cat["MAG_DATA"].unpack(sent[0].data)[:3] == (0, 32767, -32768)


def test_node_is_reproducible_from_its_generator(run_sync):
    cat = default_catalogue()

    def frames(seed):
        node = MagnetometerNode(cat, MagnetometerParams(), make_truth(), np.random.default_rng(seed), 1)
        return [bytes(m.data) for _, m in run_sync(node, range(1, 50))]

    assert frames(5) == frames(5)
    assert frames(5) != frames(6)


@pytest.mark.parametrize("kwargs, field", [
    ({"period_ticks": 0}, "period_ticks"),
    ({"period_ticks": 2.5}, "period_ticks"),
    ({"period_ticks": 10, "phase_ticks": 10}, "phase_ticks"),
    ({"period_ticks": 10, "phase_ticks": -1}, "phase_ticks"),
])
def test_bad_node_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MagnetometerNode(default_catalogue(), MagnetometerParams(), make_truth(), np.random.default_rng(0), **kwargs)
    with pytest.raises(ValueError, match="rng"):
        MagnetometerNode(default_catalogue(), MagnetometerParams(), make_truth(), 42, 10)
