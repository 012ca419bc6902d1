"""The time master and the hosts' time-frame rule (bus/clock.py, bus/integrity.py, bus/secoc.py):
a master that restarted at another tick is still followed, with SecOC off (after its
RESYNC_FRAMES - 1 announcing SYNCs) and on (at once, its SYNC authenticated)."""
from __future__ import annotations

import itertools

import pytest

from bus.catalogue import default_catalogue
from bus.clock import LockstepTimeout, TimeMaster
from bus.host import NodeHost
from bus.integrity import RESYNC_FRAMES
from bus.lockstep_bus import LockstepBus
from bus.secoc import SecOcConfig

CAT = default_catalogue()
CONFIG = SecOcConfig(bytes(range(16)))
_channels = itertools.count()


class Ticks:
    """A node that records the ticks it ran."""
    name = "TICKS"

    def __init__(self) -> None:
        self.ran: list[int] = []

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        self.ran.append(tick)


def _setup(secoc_config):
    channel = f"restart-{next(_channels)}"
    node = Ticks()
    host = NodeHost(LockstepBus(channel=channel), CAT, [node], "TICK_DONE_OBC", "flightsw", secoc_config)
    return channel, node, host


def _master(channel: str, secoc_config) -> TimeMaster:
    return TimeMaster(LockstepBus(channel=channel), CAT, ["TICK_DONE_OBC"], timeout_s=0.5,
                      secoc_config=secoc_config)


@pytest.mark.parametrize("secoc_config", [None, CONFIG], ids=["secoc off", "secoc on"])
def test_a_restarted_master_is_followed(secoc_config):
    channel, node, host = _setup(secoc_config)
    first = _master(channel, secoc_config)
    first.run_lockstep(0, 50, host.poll)
    first.bus.shutdown()                                   # the master stops...
    restarted = _master(channel, secoc_config)             # ...and comes back at tick 5000
    restarted.restart_at(5000)
    restarted.run_lockstep(5000, 20, host.poll)
    assert node.ran == list(range(50)) + list(range(5000, 5020))     # the announcing SYNCs not run
    assert host.rejects.get("tick_out_of_window", 0) == (RESYNC_FRAMES - 1 if secoc_config is None else 0)
    restarted.bus.shutdown()
    host.bus.shutdown()


def test_without_announcing_itself_a_restarted_master_is_not_followed_without_secoc():
    """The other side of the rule: one SYNC of a new sequence is what a forger can send too."""
    channel, node, host = _setup(None)
    first = _master(channel, None)
    first.run_lockstep(0, 10, host.poll)
    first.bus.shutdown()
    restarted = _master(channel, None)
    with pytest.raises(LockstepTimeout, match="no TICK_DONE_OBC for tick 5000"):
        restarted.run_lockstep(5000, 5, host.poll)
    assert node.ran == list(range(10))
    restarted.bus.shutdown()
    host.bus.shutdown()


def test_with_secoc_a_master_going_back_in_time_is_refused():
    """Its tick is its freshness: a master that restarted from an earlier tick (or a replay) is not
    followed; on hardware the tick, like any freshness value, is kept in non-volatile memory."""
    channel, node, host = _setup(CONFIG)
    first = _master(channel, CONFIG)
    first.run_lockstep(0, 30, host.poll)
    first.bus.shutdown()
    restarted = _master(channel, CONFIG)
    with pytest.raises(LockstepTimeout):
        restarted.run_lockstep(10, 3, host.poll)
    assert node.ran == list(range(30)) and host.rejects["stale_freshness"] >= 1
    restarted.bus.shutdown()
    host.bus.shutdown()
