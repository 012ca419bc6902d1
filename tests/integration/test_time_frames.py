"""One stale, forged or malformed time frame (SYNC, TICK_DONE) is rejected, counted and survived:
the run ends as the clean run does (issue 13's reproducers, in one process on the lockstep bus)."""
from __future__ import annotations

from pathlib import Path

import can
import numpy as np
import pytest

from bus.catalogue import default_catalogue
from bus.lockstep_bus import LockstepBus
from bus.receiver import total_rejects
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

SCENARIO = Path(__file__).with_name("quiet_start.toml")
CAT = default_catalogue()


def run(inject: dict[int, list[can.Message]]) -> tuple[PlantSystem, object]:
    """The quiet start with ``inject[k]`` sent by a rogue node after tick k (before SYNC k+1)."""
    scn = scenario.load(str(SCENARIO), {"scenario": {"duration_s": 20.0}})
    nodes, app = build_flight(CAT, scn)
    system = PlantSystem(scn, "lockstep", "time-frames", flight_nodes=nodes)
    rogue = LockstepBus(channel=system.buses["master"].channel_id)
    try:
        system.run(on_tick=lambda tick: [rogue.send(m) for m in inject.get(tick, ())])
    finally:
        rogue.shutdown()
    return system, app


@pytest.fixture(scope="module")
def clean():
    return run({})


def sync(tick: int) -> can.Message:
    return CAT["SYNC"].message(tick)


def done_obc(tick: int) -> can.Message:
    return CAT["TICK_DONE_OBC"].message(tick)


CASES = {
    "replayed old SYNC": ({1000: [sync(950)]}, "tick_out_of_window"),
    "SYNC far in the future": ({1000: [sync(11999)]}, "tick_out_of_window"),
    "SYNC of the wrong length": ({1000: [can.Message(arbitration_id=0x080, data=b"\x01\x02\x03\x04",
                                                     is_extended_id=False)]}, "wrong_length"),
    "TICK_DONE_OBC far ahead": ({1000: [done_obc(0xFFFFFFF0)]}, "tick_out_of_window"),
    "a burst of future TICK_DONE_OBC": ({1000: [done_obc(t) for t in range(1002, 1010)]}, "tick_out_of_window"),
}


@pytest.mark.parametrize("name", CASES)
def test_one_bad_time_frame_is_rejected_counted_and_survived(clean, name):
    inject, reason = CASES[name]
    system, app = run(inject)
    ref_system, ref_app = clean
    assert system.fsw.tick == ref_system.fsw.tick == system.scn.n_ticks - 1
    assert total_rejects(system.rejects()).get(reason, 0) >= 1
    np.testing.assert_array_equal(system.truth.q_bi, ref_system.truth.q_bi)     # the same run
    assert app.modes.history == ref_app.modes.history
