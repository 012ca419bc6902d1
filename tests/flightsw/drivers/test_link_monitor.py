"""The OBC link monitor and FDIR's link checks (flightsw/drivers/link_monitor.py,
flightsw/adcs/fdir.py ``check_links``): a wheel reporting a command timeout, a secured stream
without authentic frames, forgeries and a back-off are each an event, once, and their end too."""
from __future__ import annotations

from collections import Counter

from bus import secoc
from bus.catalogue import default_catalogue
from bus.frame import Frame
from bus.receiver import Receiver
from flightsw.adcs.fdir import LINK_EVENTS, Fdir, FdirLimits
from flightsw.drivers.link_monitor import CHECK_TICKS, STREAM_LOST_TICKS, LinkMonitor
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.controller import STATUS_CMD_TIMEOUT

CAT = default_catalogue()
CONFIG = secoc.SecOcConfig(bytes(range(16)))


def _setup(secoc_config=CONFIG):
    events = []
    fdir = Fdir(lambda t, name, **kw: events.append((t, name, kw)), FdirLimits(3800.0, 4250.0, 1e-3, 3e-3, 60.0))
    wheel = WheelDriver(CAT, secoc_config=secoc_config)
    monitor = LinkMonitor(CAT, wheel, fdir)
    rx = Receiver(CAT, Counter(), secoc_config)
    monitor.attach_receiver(rx)
    return events, wheel, monitor, rx


def _check(monitor, rx, tick):
    if rx.verifier is not None:
        rx.verifier.tick = tick
    monitor.on_sync(tick, None)


def test_a_wheel_reporting_a_command_timeout_is_an_event_and_so_is_its_end():
    events, wheel, monitor, rx = _setup(None)                 # SecOC off: the wheels' reports still count
    wheel.telemetry["Y"].tick, wheel.telemetry["Y"].status = 10, STATUS_CMD_TIMEOUT
    _check(monitor, rx, CHECK_TICKS)
    _check(monitor, rx, 2 * CHECK_TICKS)                       # still: no second event
    wheel.telemetry["Y"].status = 0
    _check(monitor, rx, 3 * CHECK_TICKS)
    assert [(n, kw) for _, n, kw in events] == [("WHEEL_CMD_LOST", {"axis": "Y"}), ("WHEEL_CMD_BACK", {"axis": "Y"})]
    assert monitor.last.wheels_without_command == set()


def test_a_stream_without_authentic_frames_for_a_second_is_lost_then_back():
    events, wheel, monitor, rx = _setup()
    tx = secoc.sender(CAT, "RW_CMD_X", CONFIG)
    assert rx.accept(tx.frame(2, 0)) is not None               # tick 0: an authentic frame
    _check(monitor, rx, CHECK_TICKS)                            # 1 s: not yet lost (200 ticks)
    _check(monitor, rx, STREAM_LOST_TICKS + CHECK_TICKS)
    assert [n for _, n, _ in events] == ["STREAM_LOST"]
    rx.verifier.tick = STREAM_LOST_TICKS + CHECK_TICKS + 1
    assert rx.accept(tx.frame(2, 0)) is not None
    _check(monitor, rx, STREAM_LOST_TICKS + 2 * CHECK_TICKS)
    assert [n for _, n, _ in events] == ["STREAM_LOST", "STREAM_BACK"]


def test_forgeries_are_one_event_per_episode_and_a_back_off_another():
    events, wheel, monitor, rx = _setup()
    tx = secoc.sender(CAT, "RW_CMD_Z", CONFIG)
    assert rx.accept(tx.frame(2, 0)) is not None
    spec = CAT["RW_CMD_Z_AUTH"]
    forged = [Frame(spec.frame_id, spec.pack(3, 1000, fv) + bytes(3)) for fv in range(2, 2 + 3 * secoc.BACKOFF_BURST)]
    for msg in forged:
        rx.accept(msg)
    later = 3 * CHECK_TICKS                                    # beyond two sync periods: no sync can explain them
    _check(monitor, rx, later)
    _check(monitor, rx, later + CHECK_TICKS)                   # nothing new: no second AUTH_FAILED
    names = [n for _, n, _ in events]
    assert names.count("AUTH_FAILED") == 1 and names.count("AUTH_BACKOFF") == 1
    assert monitor.last.forged == secoc.BACKOFF_BURST and monitor.last.backoff == 2 * secoc.BACKOFF_BURST
    assert {e.name for e in LINK_EVENTS} >= set(names)
