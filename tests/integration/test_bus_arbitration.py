"""A babbling node under the arbitration model (bus/arbitration.py): on the lowest priority id it
costs the mission nothing; on 0x000 it starves every other frame, and FDIR sees it."""
from bus.catalogue import default_catalogue
from tools import scenario
from bus.babbler import Babbler
from tools.commands.faults_cmd import QUIET
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

FLOOD = 50          # frames per 5 ms tick: more than the 5000 bits of a tick hold (about 40 of them)


def run_with_babbler(frame_id: int | None, seconds: float = 12.0):
    over = {k: dict(v) for k, v in QUIET.items()}
    over["scenario"] = {"duration_s": seconds}
    scn = scenario.load("mission", over)
    scn.windows.clear()
    nodes, app = build_flight(default_catalogue(), scn)
    ps = PlantSystem(scn, flight_nodes=nodes)       # the scenario's bus: lockstep, modelled
    if frame_id is not None:
        ps.plant.nodes.append(Babbler(frame_id, FLOOD))
    ps.run()
    app.truth = (list(ps.truth.q_bi), list(ps.truth.w_bi_sbc))
    return app, ps.bus_model()


def test_babbler_on_the_lowest_priority_id_costs_nothing():
    app, model = run_with_babbler(0x7FF)
    assert model["bus_load_pct"] > 99.0                      # the bus is full...
    others = {k: v for k, v in model["per_id"].items() if k != "0x7FF"}
    assert others and all(v["delayed"] == 0 and v["dropped"] == 0 for v in others.values())   # ...of it alone
    assert model["per_id"]["0x7FF"]["dropped"] > 0
    assert app.modes.mode == "NOMINAL"
    assert not [e for e in app.events if e.severity in ("WARNING", "ERROR")]
    clean, _ = run_with_babbler(None)
    assert app.truth == clean.truth                          # the spacecraft flew exactly as without it


def test_babbler_on_id_0_starves_the_bus_and_fdir_sees_it():
    app, model = run_with_babbler(0x000)
    mag = model["per_id"]["0x331"]                          # MAG_DATA never gets through
    assert mag["frames"] == 0 and mag["dropped"] > 0
    names = {e.name for e in app.events}
    stale = [e for e in app.events if e.name == "SENSOR_EXCLUDED"]
    assert stale and stale[0].t_s < 2.0                      # sensors stale within the driver's timeout
    assert "NODE_SILENT" in names                            # heartbeats time out
    assert app.modes.mode == "SAFE"
