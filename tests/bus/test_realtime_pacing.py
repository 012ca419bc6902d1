"""Real-time pacing (bus/clock.py): sleep-then-spin, and the arbitration model's small flushes."""
from __future__ import annotations

import bus.clock as clock
from bus.catalogue import default_catalogue
from bus.clock import SPIN_FRACTION, SPIN_S, TimeMaster
from bus.contract import TICK_S


class _SilentBus:
    def __init__(self) -> None:
        self.sent = []

    def send(self, msg) -> None:
        self.sent.append(msg)

    def recv(self, timeout=None):
        return None


def _sleeps_before_each_sync(monkeypatch, speed: float) -> tuple[list[float], float]:
    """Each sleep's end, as time left before the SYNC it waited for (s), and the run's period."""
    master = TimeMaster(_SilentBus(), default_catalogue(), [])
    period = TICK_S / speed
    ends: list[float] = []
    real_sleep, perf = clock.time.sleep, clock.time.perf_counter
    calls: list[float] = []

    def perf_counter() -> float:          # the pacing's first reading is its t0
        calls.append(perf())
        return calls[-1]

    def sleep(s: float) -> None:
        deadline = calls[0] + (master.tick + 1) * period
        ends.append(deadline - (calls[-1] + s))
        real_sleep(s)

    monkeypatch.setattr(clock.time, "perf_counter", perf_counter)
    monkeypatch.setattr(clock.time, "sleep", sleep)
    master.run_realtime(0, 20, speed)
    return ends, period


def test_sleeps_end_a_spin_margin_before_the_sync(monkeypatch):
    ends, period = _sleeps_before_each_sync(monkeypatch, 1.0)
    spin = min(SPIN_S, SPIN_FRACTION * period)
    assert ends, "the master never slept between ticks"
    assert min(ends) >= spin * 0.999          # no sleep was meant to end inside the last SPIN_S


def test_the_spin_is_a_bounded_share_of_a_short_period(monkeypatch):
    ends, period = _sleeps_before_each_sync(monkeypatch, 50.0)      # 0.1 ms periods: 25 us of spin
    assert min(ends, default=period) >= SPIN_FRACTION * period * 0.999
    assert SPIN_FRACTION * period < SPIN_S


def test_a_paced_system_flushes_the_arbitration_figures_in_small_batches():
    from bus.arbitration import REALTIME_BULK_TICKS
    from tools import scenario
    from tools.composition.wheel_system import WheelSystem
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": 0.05}})
    system = WheelSystem(scn, "lockstep", "rt-flush")
    arbiter = system.master.bus.arbiter
    system.run(realtime=True, speed=1e5)
    assert arbiter.bulk_ticks == REALTIME_BULK_TICKS


def test_the_machine_floor_is_measured_by_cyclictest_or_a_bare_loop():
    import shutil
    from tools.commands.bench import FLOOR_INTERVAL_US, bare_loop_floor, cyclictest_floor
    bare = bare_loop_floor(0.05)
    assert bare["samples"] == 10 and 0 <= bare["min_us"] <= bare["avg_us"] <= bare["max_us"]
    assert bare["late"] == 0 or bare["max_us"] > FLOOR_INTERVAL_US
    cyc = cyclictest_floor(1.0, None)
    if shutil.which("cyclictest") is None:
        assert cyc is None
    else:
        assert cyc["tool"].startswith("cyclictest -m -i 5000 -D 1")
        assert 150 <= cyc["samples"] <= 201 and cyc["min_us"] <= cyc["avg_us"] <= cyc["max_us"]
