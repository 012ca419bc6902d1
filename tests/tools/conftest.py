"""Shared fixtures of the tools tests."""
import contextlib
import threading
import time

import pytest

from bus.catalogue import default_catalogue
from flightsw.tmtc.link import MavlinkLink
from tools import scenario
from tools.composition.flight_system import build_flight


@contextlib.contextmanager
def _served_link(endpoint: str, key: bytes):
    """The ADCS application's link on ``endpoint`` (no plant: the ground protocols need none),
    serviced every 5 ms of wall time in a thread; yields (app, link)."""
    scn = scenario.load("mission")
    scn.windows.clear()
    _nodes, app = build_flight(default_catalogue(), scn)
    link = MavlinkLink(app, endpoint, key)
    stop = threading.Event()

    def serve():
        tick = 0
        while not stop.is_set():
            link.service(tick)
            tick += 1
            time.sleep(0.005)
    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        yield app, link
    finally:
        stop.set()
        th.join(5)
        link.close()


@pytest.fixture
def served_link():
    """``served_link(endpoint, key)``: a context manager yielding (app, link), see ``_served_link``."""
    return _served_link


FAULT_CAMPAIGN = '''
[[fault]]
name = "encoder frames lost"
kind = "bus"
fault = "drop"
frames = ["RW_ENC_X"]
probability = 0.05

[[fault]]
name = "wheel telemetry reordered"
kind = "bus"
fault = "reorder"
frames = ["RW_TLM_X"]
probability = 0.2

[[fault]]
name = "torquer coil Z open"
kind = "device"
overrides = { torquer = { open_coil = [false, false, true] } }

[[fault]]
name = "star tracker silent"
kind = "silence"
node = "STR"
at_s = 15.0
'''


@pytest.fixture
def fault_campaign() -> str:
    """A campaign file's text with four faults of three kinds (bus drop and reorder, device, silence),
    each of which `adcs faults --quick` detects in 30 s (tests/tools/test_faults_cmd.py)."""
    return FAULT_CAMPAIGN
