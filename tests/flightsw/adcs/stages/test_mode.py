"""FDIR and mode: |w_BO| of the estimate, the mode machine's decision with its entry into SAFE, FDIR's
re-initialisation reaching the estimator, and the ground SET_MODE guard."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from flightsw.adcs.app import AdcsApp
from flightsw.adcs.stages.mode import ModeStage, rate_bo_rad_s

N = 1.1e-3                                                  # orbit rate, rad/s
ORBIT = SimpleNamespace(a_oi=np.eye(3), orbit_rate_rad_s=N, r_eci_m=np.array([7e6, 0.0, 0.0]))
OK = {"MAG": True, "CSS": True, "FSS": True, "STR": True}


def params(**over):
    p = {q.name: q.default for q in AdcsApp.PARAMS}
    p.update(DETUMBLE_HOLD_S=10.0, **over)
    return p


class Estimator:
    """The estimation stage as the mode stage sees it."""

    def __init__(self, w=(0.0, -N, 0.0), healthy=True, sigma_rad=math.radians(1.0)) -> None:
        self.ekf = SimpleNamespace(initialised=True, healthy=healthy, q_bi=np.array([0.0, 0.0, 0.0, 1.0]),
                                   w_bi=np.asarray(w, dtype=float), sigma_attitude_rad=sigma_rad)
        self.reinitialised = 0

    def reinitialise(self) -> None:
        self.reinitialised += 1
        self.ekf = SimpleNamespace(initialised=False)


def stage():
    events = []
    sun = SimpleNamespace(direction_eci=lambda t, r: np.array([0.0, -1.0, 0.0]))
    return ModeStage(params(), (), sun, lambda t, name, **kw: events.append((t, name, kw))), events


def cycle(rec, t, **kw):
    return rec.inputs(tick=round(t / 0.005), **kw)


def with_orbit(x, **fields):
    from dataclasses import replace
    return replace(x, orbit=ORBIT, sensor_ok=OK, **fields)


def test_rate_bo_is_the_rate_against_the_orbit_frame():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    assert rate_bo_rad_s(q, np.array([0.0, -N, 0.0]), ORBIT) == pytest.approx(0.0, abs=1e-15)
    assert rate_bo_rad_s(q, np.array([0.01, -N, 0.0]), ORBIT) == pytest.approx(0.01)


def test_slow_and_converged_for_the_hold_leaves_safe_once(rec):
    m, events = stage()
    est = Estimator()
    decisions = [m.decide(with_orbit(cycle(rec, t)), est) for t in (1.0, 6.0, 11.0, 12.0)]
    assert [d.mode for d in decisions] == ["SAFE", "SAFE", "NOMINAL", "NOMINAL"]
    assert [e[1] for e in events] == ["MODE_CHANGE"] and events[0][2] == {"mode": "NOMINAL", "reason": "detumbled"}
    assert decisions[0].rate_bo == pytest.approx(0.0, abs=1e-15) and not any(d.entered_safe for d in decisions)


def test_a_fault_that_asks_for_safe_is_an_entry_into_safe(rec):
    m, events = stage()
    m.request(0.5, 1)                                    # no estimate yet: the ground's call
    assert not m.decide(with_orbit(cycle(rec, 0.95)), Estimator()).entered_safe
    d = m.decide(with_orbit(cycle(rec, 1.0), silent={"RWC_Y"}), Estimator())
    assert d.mode == "SAFE" and d.entered_safe and events[-1][2]["reason"] == "node RWC_Y silent"


def test_a_divergence_reinitialises_the_estimator_and_the_decision_has_no_estimate(rec):
    m, events = stage()
    est = Estimator(healthy=False)
    d = m.decide(with_orbit(cycle(rec, 1.0)), est)
    assert est.reinitialised == 1 and d.q_est is None and d.rate_bo is None
    assert ("ESTIMATOR_DIVERGED" in [e[1] for e in events])


@pytest.mark.parametrize("w_x_deg_s, refused", [(3.0, True), (0.6, True), (0.4, False), (None, False)])
def test_ground_nominal_is_refused_while_tumbling_in_safe(rec, w_x_deg_s, refused):
    m, _ = stage()
    if w_x_deg_s is not None:                            # the latest cycle's |w_BO| estimate
        m.decide(with_orbit(cycle(rec, 1.0)), Estimator(w=(math.radians(w_x_deg_s), -N, 0.0)))
    if refused:
        with pytest.raises(ValueError, match=r"still tumbling: \|w_BO\| \d\.\d\d deg/s, expected below "
                                             r"DETUMBLE_RATE_DEG_S 0\.50"):
            m.request(2.0, 1)
        assert m.modes.mode == "SAFE"
    else:
        assert m.request(2.0, 1) == "NOMINAL"


def test_safe_may_always_be_commanded_and_nominal_again_in_nominal(rec):
    m, _ = stage()
    m.request(0.5, 1)
    m.decide(with_orbit(cycle(rec, 1.0)), Estimator(w=(0.1, -N, 0.0)))   # fast, but not in SAFE
    assert m.request(2.0, 1) == "NOMINAL"
    assert m.request(3.0, 0) == "SAFE"
