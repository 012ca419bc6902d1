"""A failing sensor: stuck and NaN outputs with valid counters and CRCs, heartbeats untouched."""
from collections import Counter

import pytest

from bus.catalogue import default_catalogue
from bus.receiver import Receiver
from bus.transmitter import Transmitter
from plant.devices.sensor_fault import FaultySensor, SensorFaultParams

CAT = default_catalogue()


class Ramp:
    """A magnetometer stand-in: a new field every tick, a heartbeat every 10 ticks."""
    name = "MAG"

    def __init__(self):
        self.data, self.hb = Transmitter(CAT["MAG_DATA"]), Transmitter(CAT["HB_MAG"])

    def subscriptions(self):
        return {}

    def on_sync(self, tick, send):
        send(self.data.frame(1000 + tick, -2000 - tick, 3000, 1))
        if tick % 10 == 0:
            send(self.hb.frame(5))


def run(mode, at_s=0.1, ticks=60):
    node = FaultySensor(Ramp(), CAT, ["MAG_DATA"], SensorFaultParams(mode, at_s))
    rejects = Counter()
    rx = Receiver(CAT, rejects)
    out = {"MAG_DATA": [], "HB_MAG": []}
    for tick in range(ticks):
        node.on_sync(tick, lambda m: out[CAT.by_id[m.arbitration_id].name].append(rx.accept(m)))
    return out, rejects, node


def test_stuck_repeats_the_first_faulty_sample_with_fresh_counters():
    out, rejects, node = run("stuck")
    assert not rejects and None not in out["MAG_DATA"]        # every integrity check still passes
    data = [f[:3] for f in out["MAG_DATA"]]
    assert data[19] == (1019, -2019, 3000) and set(data[20:]) == {(1020, -2020, 3000)}
    assert node.altered == 40 and len(out["HB_MAG"]) == 6


def test_nan_sends_the_not_a_number_code_in_the_measurement_fields_only():
    out, rejects, _ = run("nan")
    assert not rejects
    assert out["MAG_DATA"][19][:3] == (1019, -2019, 3000)
    assert {f[:4] for f in out["MAG_DATA"][20:]} == {(-32768, -32768, -32768, 1)}   # VALID kept


def test_a_bad_fault_is_refused():
    with pytest.raises(ValueError, match="expected one of stuck, nan"):
        SensorFaultParams("sticky")
    with pytest.raises(ValueError, match="at_s"):
        SensorFaultParams("nan", float("nan"))
