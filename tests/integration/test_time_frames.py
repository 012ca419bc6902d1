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
from bus.secoc import SecOcConfig, time_sender
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

SCENARIO = Path(__file__).with_name("quiet_start.toml")
CAT = default_catalogue()


def run(inject: dict[int, list[can.Message]], duration_s: float = 20.0, bus: dict | None = None,
        channel: str = "time-frames") -> tuple[PlantSystem, object]:
    """The quiet start with ``inject[k]`` sent by a rogue node after tick k (before SYNC k+1)."""
    scn = scenario.load(str(SCENARIO), {"scenario": {"duration_s": duration_s}, **({"bus": bus} if bus else {})})
    nodes, app = build_flight(CAT, scn)
    system = PlantSystem(scn, "lockstep", channel, flight_nodes=nodes)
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


# -- issue 26: sequences of forged time frames (valid CRCs), and a master that restarted ----------
K = 1000                      # forged after tick K (before SYNC K+1)
FORGED = {
    "SYNC k+1000 then k+1001 (the two-in-a-row rule)": [sync(K + 1000), sync(K + 1001)],
    "ten SYNCs in a row ahead": [sync(K + 500 + i) for i in range(10)],
    "ten SYNCs in a row behind": [sync(K - 200 + i) for i in range(10)],
    "SYNC of the next tick, early": [sync(K + 1)] * 2,
    "ten past TICK_DONE_OBC in a row": [done_obc(K - 20 + i) for i in range(10)],
    "TICK_DONE_PLANT of this tick and the next": [CAT["TICK_DONE_PLANT"].message(K), CAT["TICK_DONE_PLANT"].message(K + 1)],
    "SYNCs and TICK_DONEs mixed": [sync(K + 7), done_obc(K + 7), sync(K + 8), done_obc(K + 8), sync(3), sync(4),
                                   done_obc(2**32 - 1), done_obc(0), sync(2**32 - 1), sync(0)],
}


@pytest.mark.parametrize("name", FORGED)
def test_up_to_ten_forged_time_frames_neither_end_the_run_nor_change_it(clean, name):
    """Before: SYNC(k+1000), SYNC(k+1001) moved every host 1000 ticks ahead and the run ended
    (LockstepTimeout: no TICK_DONE for tick 1001); ten past TICK_DONEs in a row did the same."""
    frames = FORGED[name]
    assert len(frames) <= 10
    system, app = run({K: frames})
    ref_system, ref_app = clean
    assert system.fsw.tick == ref_system.fsw.tick == system.scn.n_ticks - 1
    np.testing.assert_array_equal(system.truth.q_bi, ref_system.truth.q_bi)
    assert app.modes.history == ref_app.modes.history
    assert sum(total_rejects(system.rejects()).values()) >= 1


KEY_HEX = "71e5" * 16


def run_secoc(inject: dict[int, list[can.Message]]):
    return run(inject, 8.0, {"secoc": True, "secoc_key": KEY_HEX}, "time-frames-secoc")


def sync_mac(tick: int, mac: bytes = b"\x00\x00\x00") -> can.Message:
    return can.Message(arbitration_id=CAT["SYNC_MAC"].frame_id, data=tick.to_bytes(4, "little") + mac,
                       is_extended_id=False)


@pytest.fixture(scope="module")
def clean_secoc():
    return run_secoc({})


SECOC_FORGED = {
    "plain SYNCs ahead, sixteen in a row (enough without SecOC)": ([sync(K + 500 + i) for i in range(16)],
                                                                    "unauthenticated"),
    "SYNC_MAC with a guessed MAC, then its SYNC": ([sync_mac(K + 900, b"\x12\x34\x56"), sync(K + 900)] * 5, "bad_mac"),
    "TICK_DONE twins with a guessed MAC": ([can.Message(arbitration_id=CAT["TICK_DONE_OBC_AUTH"].frame_id,
                                                        data=(K + 1).to_bytes(4, "little") + b"\x00" * 3,
                                                        is_extended_id=False)] * 10, "bad_mac"),
}


@pytest.mark.parametrize("name", SECOC_FORGED)
def test_with_secoc_the_time_frames_are_authenticated(clean_secoc, name):
    frames, reason = SECOC_FORGED[name]
    system, app = run_secoc({K: frames})
    ref_system, ref_app = clean_secoc
    assert system.fsw.tick == ref_system.fsw.tick == system.scn.n_ticks - 1
    np.testing.assert_array_equal(system.truth.q_bi, ref_system.truth.q_bi)
    assert app.modes.history == ref_app.modes.history
    assert total_rejects(system.rejects()).get(reason, 0) >= 1


def test_with_secoc_a_replayed_sync_and_its_mac_are_refused(clean_secoc):
    """A recording of a genuine SYNC_MAC + SYNC played back later: its tick is not ahead."""
    recorded = time_sender(CAT, "SYNC", SecOcConfig(bytes.fromhex(KEY_HEX))).frame_with_counter(K - 100)
    system, _app = run_secoc({K: [recorded, sync(K - 100)]})
    np.testing.assert_array_equal(system.truth.q_bi, clean_secoc[0].truth.q_bi)
    assert total_rejects(system.rejects()).get("stale_freshness", 0) == 2      # the flight and plant hosts
