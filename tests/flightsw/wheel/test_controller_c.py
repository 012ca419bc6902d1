"""The C wheel firmware (flightsw/wheel/c/rwc.c) against the Python firmware, the reference: the same
random frame sequences, timeouts and faults give the same output frames and state, step by step."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bus.frame import Frame
from bus.nodes import AXES
from bus.receiver import Receiver
from flightsw.wheel.c import (AXIS_INDEX, RX_NOT_MINE, RX_OK, RX_REASONS, RX_SYNC, WheelControllerC, load,
                              python_state, wheel_controller)
from flightsw.wheel.c import build
from flightsw.fixedpoint import div_round, shift_round
from flightsw.wheel.controller import WheelController


# A run is a list of segments: a command (or none) at its start, then ``ticks`` SYNCs with the
# encoder behaving one way (in sequence, silent, invalid, skipping a counter, a sample twice, a
# garbage sample), then a jump of ticks with no encoder (command and encoder timeouts). The wheel
# is a crude first-order plant of the duty the firmware sent, so the loop runs through its states.
command = st.one_of(st.none(), st.tuples(st.integers(0, 3), st.integers(0, 15), st.one_of(
    st.integers(-32768, 32767), st.integers(-1100, 1100),
    st.sampled_from([0, 1023, -1023, 1024, 5000, 5001, -5001, 12000, -12001]))))
segment = st.tuples(command, st.one_of(st.integers(1, 60), st.sampled_from([19, 20, 40, 199, 200, 201])),
                    st.sampled_from(["ok", "ok", "ok", "silent", "invalid", "skip", "twice", "garbage"]),
                    st.one_of(st.just(0), st.just(0), st.integers(1, 300), st.just(2**32)))
TAU_TICKS = 60                      # test plant: fast, so a short run crosses modes and saturation
FULL_SPEED = 1470 * 1024            # counts per tick at full duty, x1024 (451 rad/s)


def frames(sent: list) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in sent]


@settings(max_examples=120)
@given(axis=st.sampled_from(AXES), segments=st.lists(segment, min_size=1, max_size=12),
       start=st.one_of(st.just(0), st.integers(0, 2**32 - 1)), w0=st.integers(-FULL_SPEED, FULL_SPEED))
def test_same_frames_and_state_as_the_python_firmware(catalogue, axis, segments, start, w0):
    py, c = WheelController(catalogue, axis), WheelControllerC(catalogue, axis)
    out_py, out_c = [], []
    tick, w, angle, counter = start, w0, 0, 0
    for cmd, ticks, enc, jump in segments:
        if cmd is not None:
            py._on_command(cmd)
            c._on_command(cmd)
        for k in range(ticks):
            w += (py.duty * FULL_SPEED // 1023 - w) // TAU_TICKS
            angle += w
            counter = (counter + (2 if enc == "skip" and k % 7 == 3 else 1)) % 256
            sample = ((angle >> 10) % 4096, 0 if enc == "invalid" else 1, counter)
            if enc == "garbage" and k % 5 == 0:
                sample = ((tick * 2654435761) % 4096, tick % 2, (tick * 7) % 256)
            if enc != "silent":
                for _ in range(2 if enc == "twice" else 1):
                    py._on_encoder(sample)
                    c._on_encoder(sample)
            py.on_sync(tick % 2**32, out_py.append)
            c.on_sync(tick % 2**32, out_c.append)
            tick += 1
            assert frames(out_c) == frames(out_py)
            assert c.state() == python_state(py)
        tick += jump
    assert out_py


def _raw(catalogue, name: str, fields: tuple, garble: int) -> Frame:
    spec = catalogue[name]
    data = bytearray(spec.pack(*fields))
    if garble == 1:
        data[0] ^= 0x10                              # CRC no longer matches
    elif garble == 2:
        data = data[:-1]                             # short
    return Frame(spec.frame_id, bytes(data))


raw_event = st.one_of(
    st.tuples(st.just("RW_ENC"), st.tuples(st.integers(0, 4095), st.integers(0, 1), st.integers(0, 255))),
    st.tuples(st.just("RW_CMD"), st.tuples(st.integers(0, 7), st.integers(0, 15), st.integers(-32768, 32767))),
    st.tuples(st.just("SYNC"), st.tuples(st.integers(0, 3))))
MODULO = {"RW_ENC": 256, "RW_CMD": 16, "SYNC": 2**32}


@settings(max_examples=100)
@given(axis=st.sampled_from(AXES), events=st.lists(st.tuples(raw_event, st.sampled_from([0, 0, 0, 0, 1, 2]),
                                                            st.booleans()), max_size=200))
def test_firmware_receiver_checks_as_the_bus_receiver(catalogue, axis, events):
    """rwc_receive (the MCU path: raw frames, SYNC among them) accepts and rejects as
    bus/receiver.py does, reason by reason; what it accepts drives the same firmware."""
    py, c = WheelController(catalogue, axis), WheelControllerC(catalogue, axis)
    rx = Receiver(catalogue)
    handlers = py.subscriptions()
    out_py, out_c = [], []
    seq = {"RW_ENC": 0, "RW_CMD": 0, "SYNC": 0}
    for (kind, fields), garble, in_sequence in events:
        i = {"RW_ENC": 2, "RW_CMD": 1, "SYNC": 0}[kind]
        if kind == "SYNC":                           # time moves on by 0..3 ticks (0: a repeat)
            seq[kind] = fields = seq[kind] + fields[0]
            fields = (fields,)
        elif in_sequence:                            # else the drawn counter: a repeat or a skip
            seq[kind] = (seq[kind] + 1) % MODULO[kind]
            fields = fields[:i] + (seq[kind],) + fields[i + 1:]
        f = _raw(catalogue, kind if kind == "SYNC" else f"{kind}_{axis}", fields, garble)
        before = dict(rx.rejects)
        got = rx.accept(f, catalogue.by_id[f.arbitration_id])
        reason = next((k for k, n in rx.rejects.items() if n != before.get(k, 0)), None)
        r = c.receive(f.arbitration_id, bytes(f.data))
        if kind == "SYNC":
            assert r == (RX_SYNC if got is not None else 1 + RX_REASONS.index(reason))
            if got is not None:
                py.on_sync(got[0], out_py.append)
                c.on_sync(c.st.sync_tick, out_c.append)
        else:
            assert r == (RX_OK if got is not None else 1 + RX_REASONS.index(reason))
            if got is not None:
                handlers[f"{kind}_{axis}"](got)
        assert c.rx_rejects == dict(rx.rejects)
        assert frames(out_c) == frames(out_py)
        assert c.state() == python_state(py)


def test_frames_of_other_nodes_are_not_mine(catalogue):
    c = WheelControllerC(catalogue, "Y")
    enc_x = catalogue["RW_ENC_X"].pack(1, 1, 1)
    assert c.receive(catalogue["RW_ENC_X"].frame_id, enc_x) == RX_NOT_MINE
    assert c.rx_rejects == {}


def test_crc_is_the_bus_crc(catalogue):
    lib = load()
    for name in ("RW_PWM_Y", "RW_TLM_Z", "RW_ENC_X", "SYNC"):
        spec = catalogue[name]
        data = spec.pack(*range(1, len(spec.signals) + 1))
        assert lib.rwc_frame_crc(spec.frame_id, data[:-1], len(data) - 1) == data[-1]


def test_the_factory_picks_the_firmware(catalogue):
    assert type(wheel_controller(catalogue, "X", "python")) is WheelController
    assert type(wheel_controller(catalogue, "X", "c")) is WheelControllerC
    with pytest.raises(ValueError, match="expected one of python, c"):
        wheel_controller(catalogue, "X", "rust")
    assert AXIS_INDEX == {"X": 0, "Y": 1, "Z": 2}


def test_no_compiler_is_a_clear_refusal(catalogue, monkeypatch, capsys):
    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    with pytest.raises(build.FirmwareBuildError, match="no C compiler found .* install gcc"):
        build.compiler()
    monkeypatch.setattr(build, "_build_root", lambda: pytest.fail("must not build without a compiler"))
    assert build.main([]) == 0                       # make setup goes on: the Python firmware needs none
    assert "not built: no C compiler" in capsys.readouterr().err
    assert build.main(["--strict"]) == 1


@settings(max_examples=200)
@given(sp=st.integers(-12000, 12000), k=st.integers(-40, 40), tie=st.booleans(), u_edge=st.integers(-2, 2),
       sign=st.sampled_from([1, -1]))
def test_rounding_ties_and_clip_edges_of_the_speed_loop(catalogue, sp, k, tie, u_edge, sign):
    """States a run rarely reaches, set in both firmwares: a speed error on a rounding tie of the
    Q8 gain product (ties away from zero) and an accumulator landing on the clip limit exactly."""
    py, c = WheelController(catalogue, "X"), WheelControllerC(catalogue, "X")
    for fw in (py, c):
        fw._on_command((2, 1, sp))
    e = 256 * k + (128 if tie else 0)                # ki * e is a tie when e = 128 mod 256 (ki odd)
    ref = div_round(sp * (1 << 22), 375)             # the speed reference of setpoint sp, Q16
    y = ref - e
    du = shift_round(py.loop.ki * e, 8)
    u = sign * (1023 << 16) - du + u_edge
    py.filter.y, py.loop.y_prev, py.loop.u = y, y, u
    c.st.y, c.st.y_prev, c.st.u = y, y, u
    out_py, out_c = [], []
    py.on_sync(0, out_py.append)
    c.on_sync(0, out_c.append)
    assert frames(out_c) == frames(out_py)
    assert c.state() == python_state(py)
