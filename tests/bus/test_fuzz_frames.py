"""Fuzzing, with a fixed budget, of the frame decoders and of every node behind them.

1. Arbitrary frames (any id, length, bytes, extended or not) into the receiver: each is accepted as
   fields within the DBC ranges or dropped and counted under one reason; nothing raises.
2. Frames that pass every integrity check (right length, counter and CRC) but carry arbitrary field
   values, mixed with SYNCs that run the ADCS cycle, into the flight host (drivers, ADCS application,
   wheel controllers) and the plant host (wheel, torquer and sensor emulators, dynamics): the data
   is nonsense, the software on either side must survive it. The authenticated command frames
   (bus/secoc.py) are built with a key, and the hosts run with SecOC on or off.
"""
from collections import Counter

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus.catalogue import default_catalogue
from bus.host import NodeHost
from bus.nodes import SYNC_ID
from bus.receiver import Receiver
from bus.secoc import SECOC_ID_OFFSET, Authenticator, SecOcConfig, time_sender
from bus.transmitter import Transmitter
from flightsw.adcs.app import CYCLE_PHASE, PERIOD_TICKS
from tools import scenario
from tools.composition.flight_system import build_flight
from tools.composition.plant_system import PlantSystem
from tools.fuzz.frames import NullBus

CAT = default_catalogue()
IDS = sorted(CAT.by_id)
SPECS = [s for s in CAT.by_id.values() if s.frame_id != SYNC_ID]
SECOC = SecOcConfig(bytes(range(16)))


def _sender(spec):
    return Authenticator(spec, spec.frame_id - SECOC_ID_OFFSET, SECOC) if spec.has_mac else Transmitter(spec)


frames = st.builds(
    lambda fid, data, ext, rtr: can.Message(arbitration_id=fid, data=b"" if rtr else data, is_extended_id=ext,
                                            is_remote_frame=rtr, dlc=len(data)),
    st.one_of(st.sampled_from(IDS), st.integers(0, 0x7FF)), st.binary(max_size=8), st.booleans(),
    st.sampled_from([False] * 9 + [True]))


@settings(max_examples=400)
@given(st.lists(frames, max_size=40))
def test_arbitrary_frames_are_accepted_in_range_or_counted(msgs):
    rejects = Counter()
    rx = Receiver(CAT, rejects)
    accepted = 0
    for msg in msgs:
        fields = rx.accept(msg)
        if fields is not None:
            accepted += 1
            spec = CAT.by_id[msg.arbitration_id]
            assert len(fields) == len(spec.signals)
            for i, lo, hi in spec.range_checks:
                assert lo <= fields[i] <= hi
    assert accepted + sum(rejects.values()) == len(msgs)


@st.composite
def sound_frames(draw):
    """(spec, payload): random raw values of the right widths for every field but the counter."""
    spec = draw(st.sampled_from(SPECS))
    payload = []
    for i, s in enumerate(spec.signals):
        if i == spec.counter_index:
            continue
        lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.signed else (0, (1 << s.length) - 1)
        payload.append(draw(st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, 0]))))
    return spec, payload


SCN = scenario.load("mission", {"scenario": {"duration_s": 10.0}})


@pytest.fixture(scope="module")
def plant_system():
    ps = PlantSystem(SCN)       # one for all examples: its state carries on from one to the next
    ps.tick = 0
    yield ps
    ps.close()


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(batches=st.lists(st.lists(sound_frames(), max_size=25), min_size=1, max_size=6), secoc_on=st.booleans())
def test_nonsense_device_data_never_breaks_the_flight_software_or_the_plant(plant_system, batches, secoc_on):
    nodes, app = build_flight(CAT, SCN)
    secoc = SECOC if secoc_on else None
    host = NodeHost(NullBus(), CAT, nodes, "TICK_DONE_OBC", "flightsw", secoc)
    plant = NodeHost(NullBus(), CAT, plant_system.plant.nodes, "TICK_DONE_PLANT", "plant", secoc)
    tx: dict[int, Transmitter] = {}
    sync = Transmitter(CAT.by_id[SYNC_ID])
    sync_mac = time_sender(CAT, "SYNC", secoc)                 # with SecOC a SYNC runs after its SYNC_MAC
    first = PERIOD_TICKS + CYCLE_PHASE - len(batches) // 2     # the ADCS 1 Hz cycle runs among these ticks
    for k, batch in enumerate(batches):
        for spec, payload in batch:
            t = tx.setdefault(spec.frame_id, _sender(spec))
            msg = t.frame(*payload)
            host.handle(msg)
            plant.handle(msg)
        for rx, tick in ((host, first + k), (plant, plant_system.tick)):
            if sync_mac is not None:
                rx.handle(sync_mac.frame_with_counter(tick))
            rx.handle(sync.frame_with_counter(tick))
        plant_system.tick += 1
    assert host.tick == first + len(batches) - 1
    assert app.cycles == (1 if first <= PERIOD_TICKS + CYCLE_PHASE < first + len(batches) else 0)
