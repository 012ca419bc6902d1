import time

import pytest

from flightsw.scheduler import Scheduler


def test_groups_run_at_their_rate_and_phase():
    s = Scheduler(0.005)
    ran = {"fast": [], "slow": []}
    s.add("fast", 10.0).tasks.append(ran["fast"].append)
    s.add("slow", 1.0, phase=190).tasks.append(ran["slow"].append)
    for tick in range(400):
        s.run(tick)
    assert ran["fast"] == list(range(0, 400, 20))
    assert ran["slow"] == [190, 390]


def test_a_slow_task_is_counted_as_a_slip():
    s = Scheduler(0.005)
    g = s.add("slow", 1.0)
    g.tasks.append(lambda tick: time.sleep(0.006))
    s.run(0)
    assert s.report()["slow"]["slips"] == 1


def test_bad_rates_are_refused():
    s = Scheduler(0.005)
    with pytest.raises(ValueError, match="whole divider"):
        s.add("odd", 3.0)
    with pytest.raises(ValueError, match="phase"):
        s.add("x", 1.0, phase=200)


def test_a_spread_task_runs_a_step_per_tick_and_the_rest_at_its_deadline():
    s = Scheduler(0.005)
    ran: list[tuple[int, str]] = []
    now = {"tick": 0}

    def task(tick):
        for name in ("inputs", "a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k"):
            ran.append((now["tick"], name))
            yield

    s.add("adcs", 1.0, phase=190, deadline_ticks=9).tasks.append(task)
    for tick in range(400):
        now["tick"] = tick
        s.run(tick)
    ticks = [t for t, _ in ran]
    assert ticks[:9] == list(range(190, 199))             # one step per tick from the release
    assert set(ticks[9:12]) == {199}                       # what is left, at the deadline
    assert ticks[12:21] == list(range(390, 399)) and s.report()["adcs"]["runs"] == 2


def test_a_short_spread_task_finishes_early():
    s = Scheduler(0.005)
    done = []

    def task(tick):
        yield
        done.append(tick)

    s.add("g", 10.0, phase=0, deadline_ticks=5).tasks.append(task)
    for tick in range(3):
        s.run(tick)
    assert done == [0] and not s.groups[0].pending


def test_a_deadline_outside_the_period_is_refused():
    with pytest.raises(ValueError, match="deadline"):
        Scheduler(0.005).add("x", 1.0, phase=0, deadline_ticks=200)
