"""OBC link monitor: what the secured command streams and the wheel controllers report, for FDIR.

Two sources, read once a second (``CHECK_TICKS``) and handed to ``Fdir.check_links``:

* the SecOC verification state of the flight host's receiver (bus/secoc.py ``Verifier``; the host
  gives it with ``attach_receiver``): refusals that are forgeries (``bad_mac`` already judged, i.e.
  not possibly a stream out of step, plus ``unauthenticated``), genuine frames refused out of step,
  frames refused unchecked (``backoff``), and per stream the tick of its last authentic frame or sync
  and how often its bucket ran empty. On hardware each receiving ECU reports its verification
  results (AUTOSAR SecOC's security events to the intrusion detection manager); here the flight
  host's receiver stands for the wheel controllers it carries, which receive RW_CMD.
* RW_TLM STATUS of each wheel (flightsw/wheel/controller.py ``STATUS_CMD_TIMEOUT``): the controller
  says it went idle because no valid command came for 1 s, whatever the cause (a jam, a stream out of
  step, a back-off).

A stream is lost when it had an authentic frame once and none for ``STREAM_LOST_TICKS`` (1 s, the
wheel controller's command timeout). Without SecOC only the wheels' reports are there.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from bus import secoc
from bus.catalogue import Catalogue
from bus.contract import TICK_S, TICKS_PER_S
from flightsw.wheel.controller import CMD_TIMEOUT_TICKS, STATUS_CMD_TIMEOUT

CHECK_TICKS = TICKS_PER_S              # checked once a second
STREAM_LOST_TICKS = CMD_TIMEOUT_TICKS  # no authentic frame for 1 s: the stream is lost
STREAM_LOST_S = STREAM_LOST_TICKS / TICKS_PER_S
WATCHED = ("RW_CMD_X", "RW_CMD_Y", "RW_CMD_Z")   # the secured streams the flight host receives


@dataclass
class LinkReport:
    """One check's view: cumulative counts, and what is lost now."""
    forged: int = 0                    # judged bad_mac + unauthenticated
    out_of_step: int = 0               # genuine frames refused out of step (a loss, not a forgery)
    backoff: int = 0                   # frames refused unchecked while a stream backed off
    backoffs: dict[str, int] = field(default_factory=dict)     # stream -> times its bucket ran empty
    lost_streams: set[str] = field(default_factory=set)        # no authentic frame for 1 s
    stream_lost_frames: dict[str, int] = field(default_factory=dict)   # stream -> frames lost so far
    wheels_without_command: set[str] = field(default_factory=set)     # RW_TLM STATUS command timeout


class LinkMonitor:
    """A flight-host node; ``fdir`` (flightsw/adcs/fdir.py) gets each check's report."""

    def __init__(self, catalogue: Catalogue, wheel_driver, fdir=None,
                 streams: tuple[str, ...] = WATCHED) -> None:
        self.name = "OBC link monitor"
        self.wheel = wheel_driver
        self.fdir = fdir
        self._twins = {catalogue[n + secoc.AUTH_SUFFIX].frame_id: n for n in streams}
        self.receiver = None
        self.tick = 0
        self.last = LinkReport()

    def attach_receiver(self, receiver) -> None:
        """The flight host's receiver (bus/host.py calls this)."""
        self.receiver = receiver

    def subscriptions(self):
        return {}

    def report(self) -> LinkReport:
        out = LinkReport(wheels_without_command={a for a in self.wheel.axes if self.wheel.telemetry[a].tick >= 0
                                                 and self.wheel.telemetry[a].status & STATUS_CMD_TIMEOUT})
        rx = self.receiver
        verifier = None if rx is None else rx.verifier
        if verifier is None:
            return out
        r = rx.rejects
        out.forged = r.get("bad_mac", 0) - verifier.unjudged() + r.get("unauthenticated", 0)
        out.out_of_step, out.backoff = r.get("out_of_step", 0), r.get("backoff", 0)
        for twin_id, name in self._twins.items():
            s = verifier.streams.get(twin_id)
            if s is None:
                continue
            out.backoffs[name] = s.backoffs
            out.stream_lost_frames[name] = s.lost
            if s.ok_tick >= 0 and self.tick - s.ok_tick > STREAM_LOST_TICKS:
                out.lost_streams.add(name)
        return out

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        if tick % CHECK_TICKS == 0 and tick > 0:
            self.last = self.report()
            if self.fdir is not None:
                self.fdir.check_links(tick * TICK_S, self.last)
