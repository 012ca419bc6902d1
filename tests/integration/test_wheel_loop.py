"""The wheel firmware drives the emulated wheels through a real python-can bus, in lockstep.

The bus comes from --can-interface / --can-channel (or python-can's configuration); by default the
in-process lockstep bus.
"""
import subprocess
import sys

import can
import pytest

from bus.clock import LockstepTimeout
from bus.contract import TICK_S
from bus.frame_bits import frame_bits
from bus.load import FRAME_BITS, NOMINAL_BITRATE
from tools import scenario
from tools.analysis.wheel_analysis import analyse
from tools.composition.wheel_system import WheelSystem


def run(can_bus_options, tmp_path, name="bus.log", **overrides):
    scn = scenario.load("wheel-step", {"scenario": overrides} if overrides else None)
    system = WheelSystem(scn, can_bus_options["interface"], can_bus_options["channel"], log_path=tmp_path / name)
    return scn, system, system.run()


@pytest.fixture(scope="module")
def full_run(can_bus_options, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    scn, system, data = run(can_bus_options, tmp)
    a = scn["analysis"]
    open_loop, closed_loop = analyse(scn.timeline, data.speed_rad_s,
                                     a["steady_window_s"], a["settle_band_rpm"])
    return scn, data, open_loop, closed_loop, tmp / "bus.log", system.bus_model()


def test_open_loop_time_constant_and_d04_speed(full_run):
    _, _, open_loop, _, _, _ = full_run
    assert sorted(s["duty"] for s in open_loop) == [0.2, 0.25, 0.3, 0.4]
    for s in open_loop:
        assert s["time_constant_s"] == pytest.approx(8.0, rel=0.05)
    d04 = next(s for s in open_loop if s["duty"] == 0.4)
    assert d04["steady_speed_rpm"] == pytest.approx(1720, abs=15)


def test_closed_loop_steps(full_run):
    _, _, _, closed_loop, _, _ = full_run
    sizes = sorted(abs(s["to_rpm"] - s["from_rpm"]) for s in closed_loop)
    assert sizes == [100, 100, 1000]
    for s in closed_loop:
        assert s["from_rpm"] == 1000
        assert s["overshoot_pct"] <= 10
        assert abs(s["steady_error_rpm"]) <= 0.5
        assert s["settling_time_s"] is not None and s["settling_time_s"] < 10
        assert s["peak_to_peak_last_window_rpm"] < 1.0          # no sustained oscillation


def test_large_step_is_torque_limited(full_run):
    scn, _, _, closed_loop, _, _ = full_run
    big = next(s for s in closed_loop if abs(s["to_rpm"] - s["from_rpm"]) == 1000)
    import math
    w0, w1 = (big["from_rpm"] * 2 * math.pi / 60, big["to_rpm"] * 2 * math.pi / 60)
    best = scn.params("wheel").time_constant_s * math.log((451 - w0) / (451 - w1))   # full duty all the way
    assert big["settling_time_s"] > best


def test_no_frame_rejected_and_load_accounted(full_run):
    """The load reported is the bus log's frames in bits over the run: each frame's actual length
    (bus/frame_bits.py) where the bus models arbitration, else its worst case (bus/load.py)."""
    scn, data, _, _, log, model = full_run
    assert all(not r for r in data.rejects.values())
    frames = list(can.LogReader(str(log)))
    assert len(frames) == data.frames
    if model is not None:
        bits = sum(frame_bits(m.arbitration_id, bytes(m.data)) for m in frames)
        assert bits == model["bits"]
        bitrate, duration_s = model["bitrate"], model["ticks"] * model["tick_s"]
    else:
        bits = sum(FRAME_BITS[m.dlc] for m in frames)
        bitrate, duration_s = NOMINAL_BITRATE, scn.n_ticks * TICK_S
    assert data.bus_load_pct == pytest.approx(100.0 * bits / (bitrate * duration_s), abs=5e-4)
    assert bits > 0


def test_bus_log_reads_back_with_python_can_and_cantools(full_run, catalogue):
    _, data, _, _, log, _ = full_run
    frames = list(can.LogReader(str(log)))
    assert len(frames) == data.frames
    assert frames[-1].timestamp == pytest.approx(170.0, abs=0.01)
    out = subprocess.run([sys.executable, "-m", "cantools", "decode", str(catalogue.db_path)],
                         stdin=open(log), capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    assert "RW_ENC_X(" in out.stdout and "ANGLE:" in out.stdout and "SYNC(" in out.stdout


def test_same_scenario_and_seed_give_identical_bus_log(can_bus_options, tmp_path):
    run(can_bus_options, tmp_path, "a.log", duration_s=20.0)
    run(can_bus_options, tmp_path, "b.log", duration_s=20.0)
    a, b = (tmp_path / "a.log").read_bytes(), (tmp_path / "b.log").read_bytes()
    assert len(a) > 100_000 and a == b


def test_bad_frames_on_the_bus_are_counted_and_harmless(can_bus_options, tmp_path, catalogue):
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": 2.0}})
    system = WheelSystem(scn, can_bus_options["interface"], can_bus_options["channel"])
    intruder = system.buses["master"].__class__(channel=system.buses["master"].channel_id)
    good = catalogue["RW_ENC_X"].message(10, 1, 7)
    bad = [can.Message(arbitration_id=0x7EE, data=b"\x00", is_extended_id=False),          # unknown
           can.Message(arbitration_id=good.arbitration_id, data=good.data[:3], is_extended_id=False),
           can.Message(arbitration_id=good.arbitration_id, data=bytes([good.data[0] ^ 1]) + good.data[1:],
                       is_extended_id=False)]                                             # bad CRC
    for msg in bad:
        intruder.send(msg)
    data = system.run()
    intruder.shutdown()
    fsw = data.rejects["flightsw"]
    assert fsw["unknown_id"] == 1 and fsw["wrong_length"] == 1 and fsw["bad_crc"] == 1
    truth_rpm = data.speed_rad_s["X"][-1] * 60 / (2 * 3.141592653589793)
    assert truth_rpm > 100                                         # the duty step went on
    # and the firmware measured it: accelerating at ~85 rpm/s, the telemetry trails the truth by the
    # filter's 97.5 ms plus up to one 100 ms telemetry period, ~17 rpm
    assert abs(data.tlm_rpm["X"][-1] - truth_rpm) < 25


def test_silent_participant_stops_lockstep_with_a_clear_error(can_bus_options):
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": 1.0}})
    system = WheelSystem(scn, can_bus_options["interface"], can_bus_options["channel"])
    system.fsw._tick_done = None                 # the flight software never reports a tick done
    with pytest.raises(LockstepTimeout, match="TICK_DONE_OBC for tick 0"):
        system.run()


def test_realtime_pacing_counts_overruns(can_bus_options):
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": 0.5}})
    data = WheelSystem(scn, can_bus_options["interface"], can_bus_options["channel"]).run(realtime=True, speed=5.0)
    rt = data.realtime
    assert rt["ticks"] == 100 and rt["lateness_ms_max"] >= rt["lateness_ms_p99"] >= rt["lateness_ms_p50"] >= 0
    # same run far faster than the code can go: every tick overruns its slot
    data = WheelSystem(scn, can_bus_options["interface"], can_bus_options["channel"]).run(realtime=True, speed=1e5)
    rt = data.realtime
    assert rt["overruns"] > 50
    assert len(rt["overrun_events"]) == min(rt["overruns"], 100)              # each overrun is an event
    ticks = [e["tick"] for e in rt["overrun_events"]]
    assert ticks == sorted(set(ticks))
    assert all(e["cause"].startswith("SYNC more than one tick") or "TICK_DONE" in e["cause"]
               for e in rt["overrun_events"])
