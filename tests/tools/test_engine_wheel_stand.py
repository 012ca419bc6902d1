"""The wheel stand's C twin (plant/c/wheel_stand.c) on the tick engine sends what the Python stand
and wheel nodes send (plant/devices/wheel.py), byte for byte, for PWM frames of every duty and
direction, gaps longer than the driver's timeout and friction that stops and reverses a rotor; its
speed and duty log is the Python nodes' state after each tick, bit for bit."""
from __future__ import annotations

import dataclasses
import random

import pytest

from bus.catalogue import default_catalogue
from bus.cbuild import CBuildError
from bus.engine import DONE, PYTHON, TickEngine
from bus.engine_checks import RxChecks
from bus.frame import Frame
from bus.host import NodeHost
from bus.nodes import AXES
from bus.transmitter import Transmitter
from plant.c.wheel_stand import WheelStandC
from plant.devices.wheel import WheelNode, WheelParams, WheelStandNode
from tools.composition.engine_build import wheel_slice_library

try:
    LIBRARY = wheel_slice_library()
except CBuildError:
    LIBRARY = None
pytestmark = pytest.mark.skipif(LIBRARY is None, reason="the wheel slice library does not build here")
TICKS = 3000


def _pwm_inputs(cat, rng):
    """{tick: [(id, data)]}: PWM frames on most ticks, silent stretches past the 0.5 s timeout."""
    tx = {a: Transmitter(cat[f"RW_PWM_{a}"]) for a in AXES}
    out, quiet_until = {}, 0
    for tick in range(TICKS):
        if tick < quiet_until or rng.random() < 0.01:
            quiet_until = max(quiet_until, tick + (rng.randrange(50, 200) if tick >= quiet_until else 0))
            out[tick] = []
            continue
        out[tick] = [(f.arbitration_id, bytes(f.data)) for f in
                     (tx[a].frame(rng.randrange(0, 1024), rng.randrange(2)) for a in AXES if tick % 20 == 3)]
    return out


@pytest.mark.parametrize("friction", [0.0, 2e-4], ids=["no friction", "coulomb friction"])
def test_the_c_stand_sends_and_logs_what_the_python_stand_does(friction):
    cat = default_catalogue()
    params = dataclasses.replace(WheelParams(), coulomb_friction_nm=friction, viscous_friction_nm_s=1e-7,
                                 initial_speed_rad_s=3.0)
    inputs = _pwm_inputs(cat, random.Random(int(friction * 1e6)))

    def nodes():
        wheels = {a: WheelNode(cat, a, params) for a in AXES}
        return WheelStandNode(wheels), wheels

    stand, py_wheels = nodes()                     # the Python reference, under its host's checks
    wheels = py_wheels
    host = NodeHost(None, cat, [stand, *wheels.values()])
    py_sent, py_speed, py_duty, prev = [], [], [], []
    for tick in range(TICKS):
        host.handle_all([Frame(i, d) for i, d in prev])
        out = []
        for node in host.nodes:
            node.on_sync(tick, lambda f: out.append((f.arbitration_id, bytes(f.data))))
        py_sent.append(out)
        py_speed.append([w.speed_rad_s for w in wheels.values()])
        py_duty.append([w.motor.duty for w in wheels.values()])
        prev = inputs[tick]

    stand, wheels = nodes()                        # the twin, started from fresh nodes
    twin = WheelStandC(LIBRARY, cat, stand, wheels, TICKS)
    engine = TickEngine(LIBRARY, cat["SYNC"].frame_id)
    checks = RxChecks(cat, LIBRARY)
    node = engine.add_c_node(1, 1, 0, twin.receive, twin.step, twin.address)
    engine.set_checks(node, checks.address)
    for fid in twin.pwm_ids:
        engine.subscribe(node, fid)
    feeder = engine.add_python(10)
    while (status := engine.run(TICKS)) != DONE:
        assert status == PYTHON and engine.due(feeder)
        for fid, data in inputs[engine.tick]:
            engine.push(10, fid, data)
    rows = engine.rows()
    engine.close()
    sent = [[] for _ in range(TICKS)]
    for tick, slot, _seq, fid, data in rows:
        if slot == 1:
            sent[tick].append((fid, data))
    assert sent == py_sent and sum(map(len, sent)) > 3 * TICKS
    assert twin.speed_rad_s.tolist() == py_speed and twin.duty.tolist() == py_duty
    assert max(abs(v) for row in py_speed for v in row) > 50 and checks.accepted > 100 and not checks.rejects
    assert list(twin.state.pwm_frames) == [w.pwm_frames for w in py_wheels.values()]
