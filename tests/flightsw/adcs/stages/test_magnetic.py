"""Magnetic control by mode: B-dot in SAFE on a fresh coil-free sample, nothing without an estimate,
momentum dumping only when asked for and the whole next period is dark."""
from types import SimpleNamespace

import numpy as np

from flightsw.adcs.app import AdcsApp
from flightsw.adcs.control.momentum_dump import MomentumDumpParams, dump_dipole
from flightsw.adcs.stages.magnetic import MagneticControl

PARAMS = {p.name: p.default for p in AdcsApp.PARAMS}


class Sky:
    def __init__(self, dark_from_s: float) -> None:
        self.dark_from_s = dark_from_s

    def eclipse(self, t_s: float) -> bool:
        return t_s >= self.dark_from_s


def mag(tick, b_nt=(20000.0, -5000.0, 30000.0)):
    return SimpleNamespace(sample_tick=tick, b_sbc_nt=np.asarray(b_nt))


def test_safe_runs_bdot_on_fresh_samples_and_restarts_it_on_entry(rec):
    m = MagneticControl(dict(PARAMS), Sky(1e9))
    assert not m.dipole(rec.inputs(tick=190, mag=mag(180)), rec.decision("SAFE"), set()).any()   # first sample
    m2 = m.dipole(rec.inputs(tick=390, mag=mag(380, (21000.0, -5000.0, 29000.0))), rec.decision("SAFE"), set())
    assert m2.any()                                                     # a rate from two samples
    restarted = m.dipole(rec.inputs(tick=590, mag=mag(580)), rec.decision("SAFE", entered_safe=True), set())
    assert not restarted.any()


def test_an_excluded_or_old_magnetometer_gives_no_bdot(rec):
    def third(sample, excluded):
        m = MagneticControl(dict(PARAMS), Sky(1e9))
        for k, b in ((180, (20000.0, -5000.0, 30000.0)), (380, (21000.0, -5000.0, 29000.0))):
            m.dipole(rec.inputs(tick=k + 10, mag=mag(k, b)), rec.decision("SAFE"), set())
        return m.dipole(rec.inputs(tick=590, mag=sample), rec.decision("SAFE"), excluded)
    fresh = mag(580, (22000.0, -5000.0, 28000.0))
    assert third(fresh, set()).any()
    assert not third(fresh, {"MAG"}).any()
    assert not third(mag(380, (21000.0, -5000.0, 29000.0)), set()).any()     # a period old


def test_no_estimate_no_dipole(rec):
    m = MagneticControl(dict(PARAMS), Sky(0.0))
    x = rec.inputs(mag=mag(180), h_w=(0.05, 0.0, 0.0))
    assert not m.dipole(x, rec.decision("NOMINAL", estimate=False, dump=True), set()).any()


def test_dumping_waits_for_a_dark_next_period_and_stops_below_its_threshold(rec):
    h = (0.03, 0.0, 0.0)                                  # 30 mNms > DUMP_START_MNMS
    x = rec.inputs(tick=190, mag=mag(180), h_w=h)
    lit = MagneticControl(dict(PARAMS), Sky(2.5))         # t = 0.95: the period 1..2 s is lit
    assert not lit.dipole(x, rec.decision("NOMINAL"), set()).any()
    dark = MagneticControl(dict(PARAMS), Sky(0.0))
    expected = dump_dipole(np.asarray(h), mag(180).b_sbc_nt * 1e-9, MomentumDumpParams(gain_per_s=PARAMS["DUMP_GAIN"]))
    assert np.array_equal(dark.dipole(x, rec.decision("NOMINAL"), set()), expected)
    low = rec.inputs(tick=390, mag=mag(380), h_w=(0.004, 0.0, 0.0))     # 4 < DUMP_STOP_MNMS
    assert not dark.dipole(low, rec.decision("NOMINAL"), set()).any()
