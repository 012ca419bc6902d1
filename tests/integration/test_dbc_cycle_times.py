"""The DBC's GenMsgCycleTime (what cantools and bus viewers show) is what the default mission sends:
every frame of the catalogue appears on the bus at the rate its cycle time states."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import can
import pytest

from bus.catalogue import default_catalogue
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

DURATION_S = 10.0


def test_every_frame_is_sent_at_its_dbc_cycle_time(tmp_path):
    cat = default_catalogue()
    scn = scenario.load("mission", {"scenario": {"duration_s": DURATION_S}})
    nodes, _app = build_flight(cat, scn)
    PlantSystem(scn, "lockstep", "cycle-times", log_path=tmp_path / "bus.log", flight_nodes=nodes).run()
    counts = Counter(m.arbitration_id for m in can.LogReader(str(tmp_path / "bus.log")))
    for msg in cat.db.messages:
        assert msg.cycle_time, f"{msg.name}: no GenMsgCycleTime in the DBC"
        expected = DURATION_S * 1000.0 / msg.cycle_time
        assert counts[msg.frame_id] == pytest.approx(expected, abs=1), \
            f"{msg.name}: {counts[msg.frame_id]} frames in {DURATION_S} s, the DBC says every {msg.cycle_time} ms"
