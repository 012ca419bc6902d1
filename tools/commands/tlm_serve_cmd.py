"""`adcs tlm serve`: the live telemetry page in the browser, or a recorded run replayed on it.

    adcs tlm serve --link udpin:127.0.0.1:14550          live, from the flight's MAVLink telemetry
    adcs tlm serve --replay out/mission                   a run folder (truth figures included)
    adcs tlm serve --replay run.tlog                      a recorded tlog
    ... --screenshot PAGE.png [--after S] [--at T]   render in headless Chromium, save, exit

The page is served on 127.0.0.1 only (``--port``, default 0: a free port, printed on the first
line). It is a display: commands go through `adcs cmd` and `adcs param`. See docs/telemetry-page.md.

Exit status: 0 done, 2 bad input (or no browser for --screenshot), 3 nothing received live within --timeout.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from tools.commands.cli import port_number
from tools.commands.parsers import command_parser
from tools.ground.station import EXIT_OK, EXIT_TIMEOUT, add_link_args, args_key, default_link, seconds

POLL_S = 0.2


def register_serve(ts) -> None:
    """Add `serve` to `adcs tlm`'s actions."""
    a = command_parser(ts, "serve", "the telemetry page in the browser (live, or a replayed run)", __doc__)
    a.add_argument("--replay", type=Path, default=None, metavar="RUN_OR_TLOG",
                   help="replay a run folder (adcs sim --out) or a .tlog instead of the live link")
    a.add_argument("--tlog", type=Path, default=None, help="live: also record what the page receives to this .tlog")
    a.add_argument("--port", type=port_number, default=0, help="TCP port on 127.0.0.1 (default 0: a free one)")
    a.add_argument("--duration", type=float, default=float("inf"), help="stop after S wall seconds")
    a.add_argument("--capacity", type=int, default=None,
                   help="samples kept per series (default 30000: 10 min at 50 Hz); memory is bounded by it")
    a.add_argument("--screenshot", type=Path, default=None, metavar="PNG",
                   help="open the page in headless Chromium, save a screenshot, exit")
    a.add_argument("--after", type=float, default=10.0, help="live --screenshot: wall seconds to wait first")
    a.add_argument("--at", type=float, default=None, help="replay --screenshot: the slider's simulation time")
    add_link_args(a)
    a.set_defaults(func=run_serve)


def _store(args):
    from flightsw.tmtc import dialect
    from tools.ground.telemetry_page.store import DEFAULT_CAPACITY, TelemetryStore
    capacity = DEFAULT_CAPACITY if args.capacity is None else args.capacity
    return TelemetryStore(capacity=capacity, mode_names=dialect.mode_names())


def run_serve(args: argparse.Namespace) -> int:
    from tools.ground.telemetry_page import sources
    from tools.ground.telemetry_page.server import PageServer
    seconds("--duration", args.duration, allow_inf=True)
    seconds("--timeout", args.timeout)
    seconds("--after", args.after)
    if args.at is not None and not math.isfinite(args.at):
        raise ValueError(f"--at {args.at}: expected a finite simulation time in s")
    if args.screenshot is not None:
        from tools.ground.telemetry_page.browser import find_browser
        if find_browser() is None:
            raise ValueError("--screenshot needs Chromium and chromedriver (Debian: apt-get install chromium "
                             "chromium-driver)")
    if args.tlog is not None and args.replay is not None:
        raise ValueError("--tlog records the live link; with --replay there is nothing new to record")
    if args.tlog is not None and args.tlog.is_dir():
        raise ValueError(f"--tlog {args.tlog}: is a directory; expected a file path such as {args.tlog / 'page.tlog'}")
    store = _store(args)
    feed = None
    if args.replay is not None:
        if args.replay.is_dir():
            sources.load_run(store, args.replay)
        else:
            sources.load_tlog(store, args.replay)
        what = store.source
    else:
        link = args.link or default_link()
        feed = sources.LiveFeed(store, link, args_key(args), args.tlog)
        store.source = f"live {link}"
        what = store.source
    server = PageServer(store, replay=args.replay is not None, port=args.port)
    url = server.start()
    if args.json:
        print(json.dumps({"url": url, "source": what}), flush=True)
    else:
        print(f"adcs tlm serve: {url} ({what}); Ctrl-C stops", flush=True)
    if feed is not None:
        feed.start()
    try:
        if args.screenshot is not None:
            return _screenshot(args, url, store, feed)
        return _wait(args, store, feed)
    finally:
        if feed is not None:
            feed.stop()
            feed.join(timeout=2.0)
        server.stop()


def _wait(args, store, feed) -> int:
    deadline = time.monotonic() + args.duration          # inf: until Ctrl-C or SIGTERM
    while time.monotonic() < deadline:
        time.sleep(POLL_S)
    if feed is not None and store.now.messages == 0:
        print(f"adcs tlm serve: nothing received on {store.source[5:]} in {args.duration:g} s", file=sys.stderr)
        return EXIT_TIMEOUT
    return EXIT_OK


def _screenshot(args, url: str, store, feed) -> int:
    from tools.ground.telemetry_page import browser
    if feed is not None:
        deadline = time.monotonic() + args.after
        while time.monotonic() < deadline:
            time.sleep(POLL_S)
        if store.now.messages == 0:
            print(f"adcs tlm serve: nothing received on {store.source[5:]} in {args.after:g} s; no screenshot",
                  file=sys.stderr)
            return EXIT_TIMEOUT
    driver = browser.open_page(url)
    try:
        if args.at is not None and feed is None:
            driver.execute_script(
                "const s = Bokeh.documents[0].get_model_by_name('time-slider');"
                "s.value = arguments[0]; s.value_throttled = arguments[0];", args.at)
        time.sleep(2.0)                     # two update periods: the plots drawn
        path = browser.screenshot(driver, args.screenshot)
    finally:
        driver.quit()
    print(f"adcs tlm serve: screenshot {path}")
    return EXIT_OK
