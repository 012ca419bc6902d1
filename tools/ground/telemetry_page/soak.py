"""Memory of the page under 50 Hz streams: ``python -m tools.ground.telemetry_page.soak``.

A sender thread plays the flight side on 127.0.0.1: ADCS_WHEELS, ADCS_ESTIMATOR, ADCS_TORQUERS,
ADCS_BUS and ATTITUDE_QUATERNION at 50 Hz of simulation time each, a HEARTBEAT a second, for
``--minutes`` of simulation time, sent as fast as the page's feed takes them (``--rate`` packets per
wall second). The page's feed (the real ``GroundLink``), its store and its Bokeh server run in this
process; with ``--browser`` a headless Chromium keeps the page open. Printed at every checkpoint:
simulation minutes sent, this process's resident memory (``/proc/self/statm``), the samples the store
holds, and the tab's JavaScript heap (``performance.memory``) where a browser is open.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import socket
import threading
import time

from flightsw.tmtc import dialect
from tools.ground.telemetry_page.server import PageServer
from tools.ground.telemetry_page.sources import LiveFeed
from tools.ground.telemetry_page.store import TelemetryStore
from tools.loopback import free_port

HZ = 50


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _messages(mod, k: int):
    ms = k * 1000 // HZ
    x = math.sin(k / 500.0)
    yield mod.MAVLink_adcs_wheels_message(ms, [1000 * x, -500 * x, 200.0], [1000 * x, 0, 0], [100, 0, 0],
                                          [2, 2, 2], [0, 0, 0], 12.0)
    yield mod.MAVLink_adcs_estimator_message(ms, [0, 0, 0, 1], [0, 0, 0], [0] * 6, 0.01, 1.0, 0.005 + 0.004 * x,
                                             0.0, 1, 1, 0, 1)
    yield mod.MAVLink_adcs_torquers_message(ms, [int(80 * x), 0, -10], [0.1, 0.0, 0.0])
    yield mod.MAVLink_adcs_bus_message(ms, 1400 * k, 0, k, 0, 0, 6 * k, 0)
    yield mod.MAVLink_attitude_quaternion_message(ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (0, 0, 0, 0))
    if k % HZ == 0:
        yield mod.MAVLink_heartbeat_message(mod.MAV_TYPE_SPACECRAFT_ORBITER, mod.MAV_AUTOPILOT_GENERIC, 1,
                                            2 if (k // (60 * HZ)) % 2 else 1, mod.MAV_STATE_ACTIVE, 3)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=20.0, help="simulation minutes of 50 Hz streams (default 20)")
    ap.add_argument("--rate", type=float, default=3000.0, help="packets per wall second (default 3000)")
    ap.add_argument("--browser", action="store_true", help="keep a headless Chromium on the page")
    args = ap.parse_args(argv)
    mod = dialect.load()
    store = TelemetryStore(mode_names=dialect.mode_names())
    port = free_port(socket.SOCK_DGRAM)
    feed = LiveFeed(store, f"udpin:127.0.0.1:{port}")
    server = PageServer(store, replay=False)
    url = server.start()
    feed.start()
    driver = None
    if args.browser:
        from tools.ground.telemetry_page import browser
        driver = browser.open_page(url)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mod.MAVLink(None, srcSystem=1, srcComponent=1)
    n = int(args.minutes * 60 * HZ)
    checkpoints = {int(m * 60 * HZ) for m in (0.5, 5, 10, 15, 20, 30, 60) if m <= args.minutes} | {n}
    start, sent = time.monotonic(), 0
    rows = []
    for k in range(n + 1):
        for m in _messages(mod, k):
            tx.sendto(m.pack(mav), ("127.0.0.1", port))
            sent += 1
        lag = sent / args.rate - (time.monotonic() - start)
        if lag > 0:
            time.sleep(lag)
        if k in checkpoints:
            time.sleep(1.5)                          # the feed and one page update catch up
            heap = None
            if driver is not None:
                heap = driver.execute_script("return performance.memory ? performance.memory.usedJSHeapSize : null")
            row = {"sim_min": round(k / HZ / 60, 2), "rss_mib": round(rss_mib(), 1),
                   "store_samples": sum(len(s.rows) for s in store.series.values()),
                   "received": store.now.messages, "sessions": server.sessions(),
                   "js_heap_mib": None if heap is None else round(heap / 2**20, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if driver is not None:
        driver.quit()
        time.sleep(4.0)
        print(json.dumps({"after_tab_closed_sessions": server.sessions()}), flush=True)
    feed.stop()
    feed.join(5)
    server.stop()
    tx.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
