"""The flight side of a mission run: OBC drivers, the ADCS application and the three wheel
controllers, as the nodes of one flight host. Built from the scenario; imports flightsw/ and bus/, and
from plant/ only the reference element set (plant/world/tle.py) that is uploaded to the OBC by default,
aged as [onboard_tle] says (plant/world/tle_age.py: the ground's older element set of the truth's orbit)."""
from __future__ import annotations

from datetime import datetime

from bus.catalogue import Catalogue
from flightsw.adcs.app import AdcsApp, AdcsConfig
from flightsw.adcs.modes import Window
from flightsw.drivers.css import CssDriver
from flightsw.drivers.fss import FssDriver
from flightsw.drivers.heartbeat import HeartbeatMonitor
from flightsw.drivers.link_monitor import LinkMonitor
from flightsw.drivers.magnetometer import MagnetometerDriver
from flightsw.drivers.star_tracker import StarTrackerDriver
from flightsw.drivers.torquer import TorquerDriver
from flightsw.drivers.wheel import WheelDriver
from flightsw.adcs.onboard.orbit import OnboardOrbit
from plant.world.tle import REFERENCE_TLE_LINE1, REFERENCE_TLE_LINE2
from plant.world.tle_age import aged_tle
from tools.composition.wheel_firmware import wheel_controllers
from tools.scenario import Scenario

MONITORED = ("RWC_X", "RWC_Y", "RWC_Z", "MAG", "CSS", "FSS", "STR", "MTQ")


def onboard_tle(scn: Scenario) -> tuple[str, str]:
    """The TLE uploaded to the OBC: the truth's [world] one, aged by [onboard_tle] (plant/world/tle_age.py)."""
    world, old = scn["world"], scn["onboard_tle"]
    try:
        return aged_tle(world["tle_line1"] or REFERENCE_TLE_LINE1, world["tle_line2"] or REFERENCE_TLE_LINE2,
                        old["age_days"], old["drag_error"])
    except ValueError as exc:
        raise ValueError(f"{scn.path.name} [onboard_tle]: {exc}") from None


def build_flight(catalogue: Catalogue, scn: Scenario) -> tuple[list, AdcsApp]:
    world = scn["world"]
    windows = tuple(Window(**w) for w in scn.windows)
    start = datetime.fromisoformat(world["start_utc"]) if world["start_utc"] else None
    line1, line2 = onboard_tle(scn)
    if start is None and line1 != (world["tle_line1"] or REFERENCE_TLE_LINE1):
        start = OnboardOrbit(world["tle_line1"] or REFERENCE_TLE_LINE1,          # the run starts at the truth's
                             world["tle_line2"] or REFERENCE_TLE_LINE2).epoch_utc  # epoch, not the old TLE's
    try:                        # the onboard orbit and time of [world]'s start: named as [world]'s, not [adcs]'s
        OnboardOrbit(line1, line2, start)
    except ValueError as exc:
        raise ValueError(f"{scn.path.name} [world]: {exc}") from None
    config = AdcsConfig(line1, line2, start, tuple(scn.flight_model.get("inertia_kg_m2", scn.params("spacecraft").inertia_kg_m2)),
                        scn.flight_model.get("max_dipole_am2", scn.params("torquer").max_dipole_am2), windows)
    drivers = {"wheel": WheelDriver(catalogue, secoc_config=scn.secoc), "mag": MagnetometerDriver(catalogue),
               "css": CssDriver(catalogue), "fss": FssDriver(catalogue), "str": StarTrackerDriver(
                   catalogue, boresight_sbc=scn.flight_model.get("star_tracker_boresight_sbc",
                                                                 scn.params("star_tracker").boresight_sbc)),
               "mtq": TorquerDriver(catalogue, secoc_config=scn.secoc),
               "hb": HeartbeatMonitor(catalogue, MONITORED)}
    try:
        app = AdcsApp(catalogue, config, drivers, scn["adcs"])
    except ValueError as exc:
        raise ValueError(f"{scn.path.name} [adcs]: {exc}") from None
    drivers["link"] = LinkMonitor(catalogue, drivers["wheel"], app.fdir)
    nodes = [drivers["hb"], drivers["link"], drivers["mag"], drivers["css"], drivers["fss"], drivers["str"], app,
             drivers["mtq"], drivers["wheel"], *wheel_controllers(catalogue, scn)]
    return nodes, app
