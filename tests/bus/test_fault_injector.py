"""Frame faults on a real python-can bus are all seen by the receivers' checks, never silent."""
import pytest

from bus.catalogue import default_catalogue
from bus.fault_injector import FaultInjectorBus, FaultRule
from tools import scenario
from tools.composition.wheel_system import WheelSystem

ENC = frozenset(default_catalogue()[f"RW_ENC_{a}"].frame_id for a in "XYZ")


def run_with(rules, seconds=5.0, seed=3):
    scn = scenario.load("wheel-step", {"scenario": {"duration_s": seconds}})
    system = WheelSystem(scn)
    injector, = system.inject_faults(rules, seed, hosts=["plant"])     # the plant's frames go through the faults
    data = system.run()
    return data, injector


@pytest.mark.parametrize("kind,reasons", [
    ("drop", {"counter_skipped"}),
    ("corrupt", {"bad_crc"}),
    ("duplicate", {"counter_repeated"}),
    ("delay", {"counter_skipped"}),
    ("reorder", {"counter_skipped"}),
])
def test_each_fault_kind_is_detected_by_the_counters(kind, reasons):
    # a delay is held for 8 frames: more than one tick's worth, so the frame falls behind the next
    # one of its stream (a delay within the tick changes nothing a receiver could tell or use)
    data, injector = run_with([FaultRule(kind, 0.02, ENC, hold=8)])
    injected = injector.injected[kind]
    seen = data.rejects["flightsw"]
    assert injected > 20
    assert reasons <= set(seen)
    assert set(seen) <= {"counter_skipped", "counter_repeated", "bad_crc"}
    if kind in ("corrupt", "duplicate"):
        assert sum(seen.values()) >= injected          # every one of them counted
    else:                                              # a run of losses is one gap; a late frame two jumps
        assert sum(seen.values()) >= 0.8 * injected


def test_the_wheel_loop_survives_lossy_encoder_frames():
    data, injector = run_with([FaultRule("drop", 0.05, ENC)], seconds=20.0)
    rpm = data.speed_rad_s["X"][-1] * 60 / (2 * 3.141592653589793)
    assert rpm > 200 and abs(data.tlm_rpm["X"][-1] - rpm) < 40     # still measuring the duty step


def test_same_seed_same_faults():
    a = run_with([FaultRule("drop", 0.03, ENC)])[1].injected
    b = run_with([FaultRule("drop", 0.03, ENC)])[1].injected
    assert a == b


@pytest.mark.parametrize("kw,match", [({"kind": "melt", "probability": 0.1}, "fault kind"),
                                      ({"kind": "drop", "probability": 1.5}, "probability"),
                                      ({"kind": "delay", "probability": 0.1, "hold": 0}, "hold")])
def test_bad_rules_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        FaultRule(**kw)


def test_the_echo_sees_what_left_after_the_faults():
    import can
    inner = can.Bus(interface="lockstep", channel="echo-test")
    echoed = []
    inj = FaultInjectorBus(inner, [FaultRule("drop", 1.0, frozenset({0x121})), FaultRule("duplicate", 1.0,
                                                                                         frozenset({0x122}))],
                           echo=echoed.append)
    for fid in (0x121, 0x122, 0x123):
        inj.send(can.Message(arbitration_id=fid, data=b"\x00", is_extended_id=False))
    assert [m.arbitration_id for m in echoed] == [0x122, 0x122, 0x123]
    inj.shutdown()
