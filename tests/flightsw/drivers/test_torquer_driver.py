"""OBC torquer driver (flightsw/drivers/torquer.py): MTQ_CMD timing and counts, MTQ_TLM pairing; and
the drivers' tick convention checked on real node hosts over the lockstep bus."""
import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from bus.host import NodeHost
from bus.lockstep_bus import LockstepBus
from bus.transmitter import Transmitter
from flightsw.drivers.magnetometer import MagnetometerDriver
from flightsw.drivers.torquer import TorquerDriver
from plant.devices.magnetometer import MagnetometerNode, MagnetometerParams
from plant.devices.torquer import TorquerNode, TorquerParams
from plant.truth import Truth

PERIOD = 200
_channels = itertools.count()


def decode(catalogue, msg):
    spec = catalogue.by_id[msg.arbitration_id]
    return spec.name, spec.decode(bytes(msg.data))


def test_command_is_sent_once_per_period_on_the_tick_before_its_start(catalogue):
    drv = TorquerDriver(catalogue)
    sent = []
    for tick in range(0, 3 * PERIOD):
        if tick == 150:
            drv.command((80, -35, 0))
        drv.on_sync(tick, lambda m, t=tick: sent.append((t, m)))
    assert [t for t, _ in sent] == [199, 399, 599]
    frames = [decode(catalogue, m) for _, m in sent]
    assert all(name == "MTQ_CMD" for name, _ in frames)
    assert [f[:3] for _, f in frames] == [(80, -35, 0), (0, 0, 0), (0, 0, 0)]   # one period only
    spec = catalogue["MTQ_CMD"]
    on_x = next(s for s in spec.signals if s.name == "ON_X")
    assert frames[0][1][0] * on_x.scale == 800.0                       # 80 counts = 800 ms
    assert drv.commands_sent == 3


@pytest.mark.parametrize("counts, field", [((81, 0, 0), r"counts\[X\]"), ((0, -81, 0), r"counts\[Y\]"),
                                           ((0, 0, 1.5), r"counts\[Z\]"), ((1, 2), "counts")])
def test_bad_commands_name_the_axis(catalogue, counts, field):
    drv = TorquerDriver(catalogue)
    with pytest.raises(ValueError, match=field):
        drv.command(counts)
    assert drv.pending == (0, 0, 0)


def test_bad_parameters(catalogue):
    with pytest.raises(ValueError, match="max_counts"):
        TorquerDriver(catalogue, max_counts=200)
    with pytest.raises(ValueError, match="period_ticks"):
        TorquerDriver(catalogue, period_ticks=0)


def run_lockstep(catalogue, plant_nodes, fsw_nodes, n_ticks, before_tick=None):
    """A SYNC sender and two hosts (plant, flight software) on one lockstep channel."""
    channel = f"test-torquer-{next(_channels)}"
    buses = [LockstepBus(channel=channel) for _ in range(3)]
    try:
        sync = Transmitter(catalogue["SYNC"])
        plant = NodeHost(buses[1], catalogue, plant_nodes, name="plant")
        fsw = NodeHost(buses[2], catalogue, fsw_nodes, name="fsw")
        for tick in range(n_ticks):
            if before_tick is not None:
                before_tick(tick)
            buses[0].send(sync.frame_with_counter(tick))
            plant.poll()
            fsw.poll()
        plant.poll()
        assert not plant.rejects and not fsw.rejects
    finally:
        for b in buses:
            b.shutdown()


def test_torquer_latches_the_command_and_reports_it(catalogue):
    mtq = TorquerNode(catalogue, TorquerParams(open_coil=(False, False, True)))
    drv = TorquerDriver(catalogue)
    dipoles = {}

    def before(tick):
        if tick == 180:
            drv.command((40, -80, 10))
        if tick - 1 in (199, 200, 279, 280, 359, 360):
            dipoles[tick - 1] = mtq.dipole_sbc_am2(tick - 1).tolist()   # after SYNC(tick - 1)
    run_lockstep(catalogue, [mtq], [drv], 2 * PERIOD + 2, before)
    assert mtq.commands == 2
    # applied from the period start (tick 200): X for 40 x 10 ms = 80 ticks, Y for 160, Z open
    assert dipoles == {199: [0.0, 0.0, 0.0], 200: [2.0, -2.0, 0.0], 279: [2.0, -2.0, 0.0],
                       280: [0.0, -2.0, 0.0], 359: [0.0, -2.0, 0.0], 360: [0.0, 0.0, 0.0]}
    tlm = drv.telemetry
    assert tlm.period_start_tick == 200 and tlm.arrival_tick == 401 and drv.last_tick == 401
    assert tlm.applied_counts == (40, -80, 0) and tlm.commanded_counts == (40, -80, 10)
    assert tlm.open_coils == (False, False, True) == drv.open_coils
    assert not tlm.mismatch and drv.mismatches == 0            # Z is excused by its open-coil bit
    assert not drv.stale() and drv.stale(401 + 401)


def test_telemetry_mismatch_is_counted(catalogue):
    drv = TorquerDriver(catalogue)
    drv.command((10, 0, 0))
    for tick in range(0, 401):                      # MTQ_TLM of SYNC 400 arrives after the OBC ran 400
        drv.on_sync(tick, lambda m: None)
    spec = catalogue["MTQ_TLM"]
    drv.subscriptions()["MTQ_TLM"](spec.unpack(spec.message(0, 0, 0, 0, 1).data))   # X did not fire
    assert drv.telemetry.period_start_tick == 200 and drv.telemetry.mismatch and drv.mismatches == 1


def test_magnetometer_sample_tick_on_real_hosts(catalogue):
    """The drivers' convention (sample_tick = arrival_tick - 1) is the tick the device sampled on."""
    truth = Truth(world=SimpleNamespace(b_eci_nt=np.array([20000.0, 0.0, -30000.0])))
    mag = MagnetometerNode(catalogue, MagnetometerParams(noise_sigma_nt=0.0), truth,
                           np.random.default_rng(0), period_ticks=20)
    drv = MagnetometerDriver(catalogue)
    seen = []

    class Probe:                                    # an OBC task running after the driver
        name = "probe"

        def subscriptions(self):
            return {}

        def on_sync(self, tick, send):
            if drv.sample is not None:
                seen.append((tick, drv.sample.sample_tick, drv.sample.arrival_tick))
    run_lockstep(catalogue, [mag], [drv, Probe()], 201)
    assert mag.samples == 11
    assert seen[0] == (1, 0, 1)                      # sampled on SYNC 0, usable from SYNC 1
    assert all(s % 20 == 0 and a == s + 1 and s < t for t, s, a in seen)
    assert drv.clean_sample.sample_tick == 180 and drv.sample.sample_tick == 200
