"""A ground SET_MODE 1 (NOMINAL) during the tumble is refused with the reason, through the link's
COMMAND_ACK DENIED and the COMMAND event (STATUSTEXT); SAFE goes on detumbling."""
import pytest

from bus.catalogue import default_catalogue
from flightsw.component import CommandRefused
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem


def test_nominal_is_refused_while_the_estimate_says_tumbling():
    scn = scenario.load("mission", {"scenario": {"duration_s": 6.0}})       # 3.5 deg/s initial tumble
    scn.windows.clear()
    nodes, app = build_flight(default_catalogue(), scn)
    PlantSystem(scn, None, None, flight_nodes=nodes).run()
    rate = app.tlm["RATE_BO_DEG_S"]
    assert rate > app.params["DETUMBLE_RATE_DEG_S"]
    with pytest.raises(CommandRefused, match="still tumbling"):
        app.command("SET_MODE", (1.0,))
    assert app.modes.mode == "SAFE"
    assert app.events[-1].name == "COMMAND" and f"refused: still tumbling: |w_BO| {rate:.2f} deg/s" in app.events[-1].text
    assert app.command("SET_MODE", (0.0,)) == "mode SAFE"                     # SAFE is always allowed
