"""The wheel-step scenario's command timeline: the OBC application that plays scripted wheel commands.

Each entry is (tick, axis, mode, value in engineering units); entries due at a tick are given to
the wheel driver, which sends them with its next command frame. It is the one writer of the wheel
setpoints in the wheel slice (tools/composition/wheel_system.py), which has no ADCS application;
in the full flight software that writer is flightsw/adcs/stages/wheel_command.py (the ground's
WHEEL_TEST command included), and the two are never composed together
(tests/flightsw/adcs/stages/test_one_writer.py).
"""
from __future__ import annotations

from dataclasses import dataclass

from flightsw.drivers.wheel import WheelDriver


@dataclass(frozen=True)
class WheelCommand:
    tick: int
    axis: str
    mode: str
    value: float


class WheelCommandTimeline:
    def __init__(self, driver: WheelDriver, timeline: list[WheelCommand]) -> None:
        self.name = "OBC wheel command timeline"
        self.driver = driver
        self.timeline = sorted(timeline, key=lambda c: c.tick)
        self._next = 0

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        timeline = self.timeline
        while self._next < len(timeline) and timeline[self._next].tick <= tick:
            c = timeline[self._next]
            self.driver.set(c.axis, c.mode, c.value)
            self._next += 1
