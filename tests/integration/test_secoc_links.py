"""SecOC on a flying mission under attack on the bus (issue 26): a jam longer than the freshness
window no longer loses the wheels for good (the streams' sync frames re-synchronise them within a
second of its end, and the refusals are counted as a loss, not as forgeries), and a brute force of
the 24-bit MAC backs the stream off and is reported; both are FDIR events."""
from __future__ import annotations

import random

import can
import pytest

from bus.babbler import Babbler
from bus.catalogue import default_catalogue
from bus.contract import TICKS_PER_S
from bus import secoc
from tools import scenario
from tools.commands.faults_cmd import QUIET
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem

CAT = default_catalogue()
KEY_HEX = "5ec0c0de" * 8
START_S = 5.0                         # the quiet start is NOMINAL by then
RECOVERY_S = 2.0                      # wanted: every stream back within 2 s of the jam's end
STREAMS = {f"RW_CMD_{a}_AUTH": "flightsw" for a in "XYZ"} | {f"RW_PWM_{a}_AUTH": "plant" for a in "XYZ"} \
    | {"MTQ_CMD_AUTH": "plant"}


class Forger:
    """No key: from ``start`` to ``end`` (ticks), ``per_tick`` RW_CMD_X_AUTH frames a tick, each a
    torque command with every freshness in turn and a random MAC (seeded)."""
    name = "FORGER"

    def __init__(self, start: int, end: int, per_tick: int) -> None:
        self.start, self.end, self.per_tick = start, end, per_tick
        self.spec = CAT["RW_CMD_X_AUTH"]
        self.rng = random.Random(26)
        self.sent = 0

    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        if self.start <= tick < self.end:
            for _ in range(self.per_tick):
                self.sent += 1
                send(can.Message(arbitration_id=self.spec.frame_id, is_extended_id=False,
                                 data=self.spec.pack_c(self.sent & 0xFF, 3, 5000) + self.rng.randbytes(3)))


def fly(attacker, seconds: float, secoc_on: bool = True, window: int = secoc.DEFAULT_WINDOW):
    over = {k: dict(v) for k, v in QUIET.items()}
    over["scenario"] = {"duration_s": seconds}
    if secoc_on:
        over["bus"] = {"secoc": True, "secoc_key": KEY_HEX, "secoc_window": window}
    scn = scenario.load("mission", over)
    scn.windows.clear()
    nodes, app = build_flight(CAT, scn)
    ps = PlantSystem(scn, flight_nodes=nodes)
    ps.plant.nodes.append(attacker)
    ctl = {n.axis: n for n in nodes if getattr(n, "name", "").startswith("RWC_")}
    senders = {f"RW_CMD_{a}_AUTH": app.d["wheel"]._cmd[a] for a in "XYZ"} if secoc_on else {}
    senders |= {f"RW_PWM_{a}_AUTH": ctl[a]._pwm for a in "XYZ"} | {"MTQ_CMD_AUTH": app.d["mtq"]._tx} \
        if secoc_on else {}
    end = getattr(attacker, "until_tick", None) or getattr(attacker, "end", None)
    sent_at_end, back = {}, {}

    def watch(tick: int) -> None:
        """The tick each stream's receiver first accepts a frame sent after the attack ended."""
        if tick == end:
            sent_at_end.update({n: s.freshness for n, s in senders.items()})
        if tick < end:
            return
        for name, host in STREAMS.items():
            state = ps.hosts[host].receiver.verifier.streams.get(CAT[name].frame_id) if secoc_on else None
            if name not in back and state is not None and name in sent_at_end and state.last > sent_at_end[name]:
                back[name] = (tick - end) / TICKS_PER_S
    ps.run(on_tick=watch)
    return {"app": app, "ps": ps, "back": back, "controllers": ctl, "rejects": ps.rejects(),
            "events": [(e.t_s, e.name, e.text) for e in app.events]}


def jam_recovery(jam_s: float, window: int = secoc.DEFAULT_WINDOW, after_s: float = 4.0) -> dict:
    """The quiet start with SecOC on and a 50-frame babbler on 0x000 from 5 s for ``jam_s``: the
    run, with ``back`` (stream -> s from the jam's end to its receiver's first frame sent after it).
    docs/bus-security.md's figures: ``python -c "from tests.integration.test_secoc_links import
    jam_recovery as j; print(j(120.0)['back'])"``."""
    end = int((START_S + jam_s) * TICKS_PER_S)
    run = fly(Babbler(0x000, 50, int(START_S * TICKS_PER_S), end), START_S + jam_s + after_s, window=window)
    run["end_tick"] = end
    return run


def _names(run, since_s: float = 0.0) -> list[str]:
    return [n for t, n, _ in run["events"] if t >= since_s]


@pytest.mark.parametrize("jam_s, window", [(27.0, secoc.DEFAULT_WINDOW), (3.0, 10)])
def test_a_jam_longer_than_the_window_no_longer_loses_the_wheels(jam_s, window):
    """Issue 26: a keyless babbler on 0x000 makes more than ``window`` frames of every secured stream
    go missing. Before: every genuine frame after it refused as bad_mac, the wheels idle for good,
    no event. Now: every stream back within 2 s, the refusals counted out_of_step, FDIR saw it."""
    run = jam_recovery(jam_s, window)
    end = run["end_tick"]
    assert set(run["back"]) == set(STREAMS), run["back"]
    assert max(run["back"].values()) <= RECOVERY_S
    for c in run["controllers"].values():
        assert c._last_cmd_tick > end and c.status == 0       # commanded again, no command timeout
    for host in ("flightsw", "plant"):
        counts = run["rejects"][host]
        assert "bad_mac" not in counts and "stale_freshness" not in counts     # a loss, not a forgery
    assert run["rejects"]["flightsw"]["out_of_step"] >= 3
    streams = run["ps"].hosts["flightsw"].receiver.verifier.streams
    assert all(streams[CAT[f"RW_CMD_{a}_AUTH"].frame_id].lost > window for a in "XYZ")
    during = _names(run, START_S)
    assert during.count("STREAM_LOST") == 3 and during.count("STREAM_BACK") == 3
    assert "AUTH_FAILED" not in during and "AUTH_BACKOFF" not in during
    assert run["app"].channel("LINK_AUTH")[0] == 0 and run["app"].channel("LINK_LOST") == ""


def test_without_secoc_the_same_jam_recovers_too():
    end = int((START_S + 3.0) * TICKS_PER_S)
    run = fly(Babbler(0x000, 50, int(START_S * TICKS_PER_S), end), START_S + 5.0, secoc_on=False)
    assert all(c._last_cmd_tick > end and c.status == 0 for c in run["controllers"].values())


def test_a_brute_force_of_the_mac_backs_the_stream_off_and_is_reported():
    """20 forged RW_CMD_X_AUTH a tick (4,000 a second) for 4 s: 16 MACs checked, then one a second;
    none accepted; the stream and wheel X are lost while it lasts (the cost: a denial of service,
    like a jam), FDIR reports the forgery, the back-off, the lost stream and the idle wheel, and
    the stream is back within 2 s of the forger stopping."""
    start, seconds = int(START_S * TICKS_PER_S), 4.0
    end = start + int(seconds * TICKS_PER_S)
    forger = Forger(start, end, 20)
    run = fly(forger, START_S + seconds + 4.0)
    flight = run["rejects"]["flightsw"]
    assert flight["bad_mac"] <= secoc.BACKOFF_BURST + seconds + 1          # MACs checked for the forger
    assert flight["bad_mac"] + flight["backoff"] + flight.get("stale_freshness", 0) >= forger.sent
    assert run["controllers"]["X"].mode != 1                              # never obeyed (duty mode)
    names = _names(run, START_S)
    for event in ("AUTH_FAILED", "AUTH_BACKOFF", "STREAM_LOST", "WHEEL_CMD_LOST", "STREAM_BACK", "WHEEL_CMD_BACK"):
        assert event in names, (event, names)
    assert [text for _, n, text in run["events"] if n == "STREAM_LOST"] == ["RW_CMD_X: no authentic frame for 1.0 s"]
    assert run["back"]["RW_CMD_X_AUTH"] <= RECOVERY_S
    assert run["app"].channel("LINK_AUTH")[0] >= secoc.BACKOFF_BURST
