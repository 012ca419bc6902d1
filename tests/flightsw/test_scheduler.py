import time

import pytest

from flightsw.scheduler import Scheduler


def test_groups_run_at_their_rate_and_phase():
    s = Scheduler()
    ran = {"fast": [], "slow": []}
    s.add("fast", 10.0).tasks.append(ran["fast"].append)
    s.add("slow", 1.0, phase=190).tasks.append(ran["slow"].append)
    for tick in range(400):
        s.run(tick)
    assert ran["fast"] == list(range(0, 400, 20))
    assert ran["slow"] == [190, 390]


def test_a_slow_task_is_a_wall_clock_slip_reported_only_for_the_wall_clock():
    s = Scheduler()
    g = s.add("slow", 1.0)
    g.tasks.append(lambda tick: time.sleep(0.006))
    s.run(0)
    assert s.report(wall_clock=True)["slow"]["wall_slips"] == 1 and s.report(wall_clock=True)["slow"]["max_run_ms"] > 5
    assert s.report(wall_clock=False)["slow"] == {"runs": 1, "slips": 0}      # lockstep: it finished by its deadline


def _spread(log: list):
    def task(tick):
        for step in range(12):
            log.append(step)
            yield
    return task


def test_in_lockstep_every_release_meets_its_deadline_tick():
    s = Scheduler()
    s.add("adcs", 1.0, phase=190, deadline_ticks=9).tasks.append(_spread([]))
    s.add("fast", 10.0).tasks.append(lambda tick: None)
    for tick in range(2000):
        s.run(tick)
    assert s.report(wall_clock=False) == {"adcs": {"runs": 10, "slips": 0}, "fast": {"runs": 100, "slips": 0}}


def test_missed_sync_ticks_are_slips_in_simulated_time():
    s = Scheduler()
    log: list = []
    s.add("adcs", 1.0, phase=190, deadline_ticks=9).tasks.append(_spread(log))
    s.add("fast", 10.0).tasks.append(lambda tick: None)
    for tick in [*range(0, 195), *range(205, 400)]:       # ticks 195..204 lost: the deadline 199 missed
        s.run(tick)
    r = s.report(wall_clock=False)
    assert r["adcs"] == {"runs": 2, "slips": 1} and len(log) == 24     # the late cycle finished at tick 205
    assert r["fast"] == {"runs": 19, "slips": 1}                        # its release at tick 200 skipped


def test_bad_rates_are_refused():
    s = Scheduler()
    with pytest.raises(ValueError, match="whole divider"):
        s.add("odd", 3.0)
    with pytest.raises(ValueError, match="phase"):
        s.add("x", 1.0, phase=200)


def test_a_spread_task_runs_a_step_per_tick_and_the_rest_at_its_deadline():
    s = Scheduler()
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
    assert ticks[12:21] == list(range(390, 399)) and s.report(wall_clock=False)["adcs"]["runs"] == 2


def test_a_short_spread_task_finishes_early():
    s = Scheduler()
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
        Scheduler().add("x", 1.0, phase=0, deadline_ticks=200)
