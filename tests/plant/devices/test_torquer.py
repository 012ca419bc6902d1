"""Torquer driver: on-times on the 10 ms grid, at most 80 % of the period, coil-free window."""
import numpy as np
import pytest

from bus.contract import TICK_S
from plant.devices.torquer import TorquerNode, TorquerParams


def node(catalogue, **kw):
    return TorquerNode(catalogue, TorquerParams(**kw))


def run_period(n, counts, start_tick=0):
    sent = []
    n._on_command((*counts, 0))
    dipoles = []
    for tick in range(start_tick, start_tick + 200):
        n.on_sync(tick, sent.append)
        dipoles.append(n.dipole_sbc_am2(tick))
    return np.array(dipoles), sent


def test_on_time_counts_of_10_ms(catalogue):
    n = node(catalogue, max_dipole_am2=2.0)
    d, _ = run_period(n, (80, -40, 0))
    on_s = (d != 0).sum(axis=0) * TICK_S
    assert on_s == pytest.approx([0.8, 0.4, 0.0])
    assert d[0].tolist() == [2.0, -2.0, 0.0]
    # 2 A m^2 for 800 ms acts as 1.6 A m^2 over the 1 s period (docs/reference.md's scaling rule)
    assert d.mean(axis=0)[0] == pytest.approx(1.6)
    # the last 200 ms of the period are coil-free: the magnetometer's window
    assert not d[160:].any()


def test_mean_dipole_over_a_dynamics_step_is_the_on_fraction(catalogue):
    n = node(catalogue, max_dipole_am2=2.0)
    run_period(n, (13, 0, 0))                      # 130 ms
    n._on_command((13, 0, 0, 0))
    n.on_sync(200, lambda m: None)
    assert n.mean_dipole_sbc_am2(200, 10)[0] == pytest.approx(2.0)          # 0-50 ms fully on
    assert n.mean_dipole_sbc_am2(220, 10)[0] == pytest.approx(2.0 * 0.6)    # 100-150 ms: 30 of 50 ms
    assert n.mean_dipole_sbc_am2(230, 10)[0] == 0.0


def test_command_not_renewed_leaves_the_coils_off(catalogue):
    n = node(catalogue)
    run_period(n, (50, 50, 50))
    for tick in range(200, 400):
        n.on_sync(tick, lambda m: None)
    assert n.applied == (0, 0, 0)


def test_open_coil_never_conducts_and_is_reported(catalogue):
    n = node(catalogue, open_coil=(False, True, False))
    _, _ = run_period(n, (30, 30, 30))
    sent = []
    n.on_sync(200, sent.append)
    tlm = next(catalogue["MTQ_TLM"].unpack(m.data) for m in sent if m.arbitration_id == catalogue["MTQ_TLM"].frame_id)
    assert tlm[:4] == (30, 0, 30, 2)


@pytest.mark.parametrize("kw,match", [({"max_dipole_am2": 0.0}, "max_dipole_am2"),
                                      ({"max_dipole_am2": float("nan")}, "max_dipole_am2"),
                                      ({"period_s": 0.5}, "period_s")])
def test_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        TorquerParams(**kw)
