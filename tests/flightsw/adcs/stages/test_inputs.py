"""The inputs stage: which samples a cycle fuses (since the estimator's last, FDIR exclusions and
the USE_* switches obeyed, the CSS only without an FSS sample), the wheels' speeds into the momentum
history, and the sensors' health as FDIR reads it."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from bus.contract import TICK_S
from flightsw.adcs.app import AdcsApp
from flightsw.adcs.stages.inputs import InputStage

PARAMS = {p.name: p.default for p in AdcsApp.PARAMS}


class Sensor:
    """A sensor driver with samples at ``ticks`` (a sun vector, a field, three stars)."""

    def __init__(self, ticks=(), valid=True, last_frame_tick=180) -> None:
        self.ticks, self.valid = list(ticks), valid
        self.last_frame_tick, self.last_tick, self.repeats = last_frame_tick, (self.ticks or [-1])[-1], 0
        self.noise_sigma_nt, self.sigma_rad = 100.0, 0.01
        self.clean_sample = None

    def sample(self, k):
        s = np.array([0.0, 0.6, 0.8])
        return SimpleNamespace(sample_tick=k, clean=True, b_sbc_nt=s * 3e4, sun_sbc=s, sigma_rad=1e-3,
                               body_sbc=[s] * 3, ref_eci=[s] * 3)

    def samples_since(self, since):
        return [self.sample(k) for k in self.ticks if k > since]

    def stale(self, tick):
        return not self.ticks


def drivers(fss=(), css=(150,), mag=(160, 180), star=(), wheel_ticks=(150, 170)):
    tlm = {a: SimpleNamespace(tick=wheel_ticks[-1], speed_rpm=rpm, duty_fraction=0.0)
           for a, rpm in zip("XYZ", (600.0, -300.0, 0.0))}
    return {"mag": Sensor(mag), "css": Sensor(css), "fss": Sensor(fss), "str": Sensor(star),
            "wheel": SimpleNamespace(telemetry=tlm), "mtq": SimpleNamespace(open_coils=(False,) * 3),
            "hb": SimpleNamespace(nodes=("RWC_X",), silent=lambda n, k: False)}


def stage(d, **params):
    orbit = SimpleNamespace(state=lambda tick: None, eci=lambda t: (np.array([7e6, 0.0, 0.0]), np.zeros(3)))
    field = SimpleNamespace(b_eci_nt=lambda t: np.array([2e4, 0.0, 0.0]))
    sun = SimpleNamespace(direction_eci=lambda t, r: np.array([1.0, 0.0, 0.0]))
    return InputStage(d, orbit, field, sun, dict(PARAMS, **params)), dict(PARAMS, **params)


def names(x):
    return [(k, sorted(m.name for m in ms)) for k, ms in x.meas]


def test_every_sample_since_the_estimators_last_grouped_by_tick():
    s, p = stage(drivers(mag=(120, 160, 180)))
    x = s.read(190, p, set(), since_tick=140)
    assert names(x) == [(150, ["CSS"]), (160, ["MAG"]), (180, ["MAG"])]
    assert names(stage(drivers(mag=(120, 160, 180)), FUSE_ALL_SAMPLES=0)[0].read(190, p, set(), 140))[-1] == \
        (180, ["MAG"])


def test_the_css_only_without_an_fss_sample_and_its_latest_only():
    s, p = stage(drivers(fss=(170,), css=(150, 175)))
    assert names(s.read(190, p, set(), 140)) == [(160, ["MAG"]), (170, ["FSS"]), (180, ["MAG"])]
    s, p = stage(drivers(css=(150, 175)))
    assert names(s.read(190, p, set(), 140)) == [(160, ["MAG"]), (175, ["CSS"]), (180, ["MAG"])]


@pytest.mark.parametrize("how", ["excluded", "switched off"])
def test_excluded_or_switched_off_sensors_are_left_out(how):
    s, p = stage(drivers(star=(170,)), **({"USE_STR": 0, "USE_MAG": 0} if how == "switched off" else {}))
    x = s.read(190, p, {"STR", "MAG"} if how == "excluded" else set(), 140)
    assert names(x) == [(150, ["CSS"])]


def test_the_wheel_speeds_go_into_the_momentum_history():
    s, p = stage(drivers())
    x = s.read(190, p, set(), None)
    rpm = 2 * math.pi / 60
    assert np.allclose(x.w_speed, [600 * rpm, -300 * rpm, 0.0]) and x.wheels_reporting
    assert np.allclose(s.wheel_h.at(10.0), x.h_w)          # held after the last point


def test_the_magnetometer_must_be_valid_a_sun_sensor_only_heard():
    d = drivers(fss=())
    d["mag"].last_tick = -1                                   # frames, but no valid sample
    s, p = stage(d)
    ok = s.read(190, p, set(), None).sensor_ok
    assert ok == {"MAG": False, "CSS": True, "FSS": True, "STR": True}
    d["fss"].last_frame_tick = 190 - round(p["STALE_S"] / TICK_S) - 1
    assert not s.read(190, p, set(), None).sensor_ok["FSS"]
