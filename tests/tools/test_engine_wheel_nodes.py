"""The tick engine (bus/c/engine.c) carrying the C wheel firmware unchanged (flightsw/wheel/c/rwc.c
behind rwc_node.c, linked by tools/composition/engine_build.py): every frame the three controllers
send on the engine, with a Python node feeding encoder samples every tick and commands every 20
ticks through eng_push, is the frame the same firmware sends through its ctypes wrapper fed the
same frames raw, byte for byte and in the host's order; the rows come out in (tick, slot, seq)
order with SYNC and the TICK_DONEs the Python time frames' bytes."""
from __future__ import annotations

import ctypes

import pytest

from bus.catalogue import default_catalogue
from bus.cbuild import CBuildError
from bus.engine import DONE, PYTHON, TickEngine
from bus.nodes import AXES
from bus.transmitter import Transmitter
from flightsw.wheel.c import AXIS_INDEX, State, WheelControllerC, load
from flightsw.wheel.controller import ROTOR_INERTIA_NKGM2
from tools.composition.engine_build import wheel_slice_library

try:
    LIBRARY = wheel_slice_library()
except CBuildError as exc:                        # no compiler: the Python path is the only one
    LIBRARY, REASON = None, str(exc).splitlines()[0]
pytestmark = pytest.mark.skipif(LIBRARY is None, reason="the wheel slice library does not build here")
TICKS = 1200
PLANT_SLOT, FSW_SLOT = 1, 10            # a Python node first, the three controllers after it


def _inputs(cat):
    """Encoder frames every tick (a wheel speeding up), commands every 20 ticks: {tick: frames}."""
    enc = {a: Transmitter(cat[f"RW_ENC_{a}"]) for a in AXES}
    cmd = {a: Transmitter(cat[f"RW_CMD_{a}"]) for a in AXES}
    out = {}
    for tick in range(TICKS):
        frames = [enc[a].frame((tick * tick // (40 + 7 * i)) % 4096, 1) for i, a in enumerate(AXES)]
        if tick % 20 == 7:
            frames += [cmd[a].frame(2, 300 + 50 * i + tick // 200) for i, a in enumerate(AXES)]
        out[tick] = [(f.arbitration_id, bytes(f.data)) for f in frames]
    return out


def _reference(cat, inputs):
    """The ctypes firmware: frames of tick k - 1 and SYNC(k) raw, then rwc_step(k), per tick."""
    nodes = [WheelControllerC(cat, a) for a in AXES]
    sync = Transmitter(cat["SYNC"])
    sent, prev = [], []
    for tick in range(TICKS):
        s = sync.frame_with_counter(tick)
        for frame_id, data in prev + [(s.arbitration_id, bytes(s.data))]:
            for node in nodes:
                node.receive(frame_id, data)
        out = []
        for node in nodes:
            node.on_sync(tick, lambda f: out.append((f.arbitration_id, bytes(f.data))))
        prev = inputs[tick] + out                  # the host order: the plant's frames, then the controllers'
        sent.append(out)
    return sent


def test_the_firmware_on_the_engine_sends_what_it_sends_through_its_wrapper():
    cat = default_catalogue()
    inputs = _inputs(cat)
    firmware = load()
    lib = ctypes.CDLL(str(LIBRARY))
    engine = TickEngine(LIBRARY, cat["SYNC"].frame_id)
    plant = engine.add_python(PLANT_SLOT)
    states = []
    receive, step = (ctypes.cast(getattr(lib, f), ctypes.c_void_p).value for f in ("rwc_node_receive", "rwc_node_step"))
    for a in AXES:
        st = State()
        firmware.rwc_init(ctypes.pointer(st), AXIS_INDEX[a], ROTOR_INERTIA_NKGM2, 0)   # the same reset
        states.append(st)
        node = engine.add_c_node(FSW_SLOT, 1, 0, receive, step, ctypes.addressof(st))
        for name in ("SYNC", f"RW_ENC_{a}", f"RW_CMD_{a}"):
            engine.subscribe(node, cat[name].frame_id)
    engine.add_tick_frame(PLANT_SLOT + 1, cat["TICK_DONE_PLANT"].frame_id)
    engine.add_tick_frame(FSW_SLOT + 1, cat["TICK_DONE_OBC"].frame_id)
    crossings = 0
    while (status := engine.run(TICKS)) != DONE:
        assert status == PYTHON and engine.due(plant)
        crossings += 1
        for frame_id, data in inputs[engine.tick]:
            engine.push(PLANT_SLOT, frame_id, data)
    rows = engine.rows()
    engine.close()
    assert crossings == TICKS
    assert rows == sorted(rows, key=lambda r: (r[0], r[1] > 0, r[1], r[2]))
    by_tick = {}
    for tick, slot, _seq, frame_id, data in rows:
        by_tick.setdefault((tick, slot), []).append((frame_id, data))
    reference = _reference(cat, inputs)
    assert sum(map(len, reference)) > 3 * TICKS // 20        # PWM every speed-loop step, TLM, heartbeats
    sync, done_p, done_o = (Transmitter(cat[n]) for n in ("SYNC", "TICK_DONE_PLANT", "TICK_DONE_OBC"))
    for tick in range(TICKS):
        assert by_tick.get((tick, FSW_SLOT), []) == reference[tick]
        assert by_tick[(tick, PLANT_SLOT)] == inputs[tick]
        for slot, tx in ((0, sync), (PLANT_SLOT + 1, done_p), (FSW_SLOT + 1, done_o)):
            f = tx.frame_with_counter(tick)
            assert by_tick[(tick, slot)] == [(f.arbitration_id, bytes(f.data))]
    assert all(st.mode == 2 and st.rejected_commands == 0 and not any(st.rx_rejects) for st in states)


def test_bad_arguments_are_refused_in_one_line():
    cat = default_catalogue()
    engine = TickEngine(LIBRARY, cat["SYNC"].frame_id)
    with pytest.raises(ValueError, match="add_python refused"):
        engine.add_python(1, period=20, phase=20)
    with pytest.raises(ValueError, match="push refused"):
        engine.push(1, 0x123, b"\x00")                # no tick is open
    engine.close()
