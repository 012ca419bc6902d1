"""The DBC's GenMsgCycleTime (what cantools and bus viewers show) is what the default mission sends:
every frame of the catalogue appears on the bus at the rate its cycle time states."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import can
import pytest

from bus.catalogue import default_catalogue
from bus.secoc import AUTH_SUFFIX, SYNC_PREFIX, TIME_MAC
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

DURATION_S = 10.0


@pytest.mark.parametrize("secoc_on", [False, True])
def test_every_frame_is_sent_at_its_dbc_cycle_time(tmp_path, secoc_on):
    """With SecOC off the authenticated twins (``_AUTH``, bus/secoc.py), the streams' sync frames
    and SYNC_MAC are never sent; with it on they are sent at the cycle time and the plain frames the
    twins replace (commands, TICK_DONE) never."""
    cat = default_catalogue()
    over = {"scenario": {"duration_s": DURATION_S}}
    if secoc_on:
        over["bus"] = {"secoc": True, "secoc_key": "ab" * 16}
    scn = scenario.load("mission", over)
    nodes, _app = build_flight(cat, scn)
    PlantSystem(scn, "lockstep", "cycle-times", log_path=tmp_path / "bus.log", flight_nodes=nodes).run()
    counts = Counter(m.arbitration_id for m in can.LogReader(str(tmp_path / "bus.log")))
    secured = {name[:-len(AUTH_SUFFIX)] for name in cat.by_name if name.endswith(AUTH_SUFFIX)}
    secoc_only = {n for n in cat.by_name if n.endswith(AUTH_SUFFIX) or n.startswith(SYNC_PREFIX) or n == TIME_MAC}
    for msg in cat.db.messages:
        assert msg.cycle_time, f"{msg.name}: no GenMsgCycleTime in the DBC"
        if (msg.name in secoc_only and not secoc_on) or (msg.name in secured and secoc_on):
            assert counts[msg.frame_id] == 0, f"{msg.name}: sent with SecOC {'on' if secoc_on else 'off'}"
            continue
        expected = DURATION_S * 1000.0 / msg.cycle_time
        assert counts[msg.frame_id] == pytest.approx(expected, abs=1), \
            f"{msg.name}: {counts[msg.frame_id]} frames in {DURATION_S} s, the DBC says every {msg.cycle_time} ms"
