"""Wheel controller node: modes, torque ramp, fault flags, frames it sends; each test runs on the
Python firmware and on the C firmware (flightsw/wheel/c/)."""
import math

import pytest

from bus.catalogue import default_catalogue
from flightsw.drivers.wheel import WheelDriver
from flightsw.wheel.controller import (CMD_TIMEOUT_TICKS, MODE_DUTY, MODE_IDLE, MODE_SPEED, MODE_TORQUE,
                                       STATUS_CMD_REJECTED, STATUS_CMD_TIMEOUT, STATUS_ENCODER_FAULT, TLM_SPEED_Q)
from flightsw.wheel.c import wheel_controller
from flightsw.wheel.encoder import ENCODER_BITS

COUNT_RPM = 60 / (2 ** ENCODER_BITS * 0.005)      # 1 count per 5 ms tick, rpm
REF = [s.name for s in default_catalogue()["RW_TLM_X"].signals].index("REF")   # in the unpacked frame


class Harness:
    def __init__(self, catalogue, firmware):
        self.cat = catalogue
        self.rwc = wheel_controller(catalogue, "X", firmware)
        self.sent = []
        self.tick = 0
        self.angle = 0
        self.counter = 0

    def run(self, ticks, counts_per_tick=0, encoder=True, extra_count_every=0):
        """``ticks`` SYNCs, the wheel turning ``counts_per_tick`` (plus one count every
        ``extra_count_every`` ticks when not 0, a speed between two whole counts per tick)."""
        for _ in range(ticks):
            if encoder:
                extra = 1 if extra_count_every and self.tick % extra_count_every == 0 else 0
                self.angle = (self.angle + counts_per_tick + extra) % 4096
                self.counter = (self.counter + 1) % 256
                self.rwc._on_encoder((self.angle, 1, self.counter))
            self.rwc.on_sync(self.tick, self.sent.append)
            self.tick += 1

    def command(self, mode, sp):
        self.rwc._on_command((mode, 0, sp))

    def last(self, name):
        spec = self.cat[name]
        return next(spec.unpack(m.data) for m in reversed(self.sent) if m.arbitration_id == spec.frame_id)


@pytest.fixture(params=["python", "c"])
def h(catalogue, request):
    return Harness(catalogue, request.param)


def test_duty_mode_sends_pwm_with_direction(h):
    h.command(MODE_DUTY, -409)
    h.run(21)
    duty, direction, _ = h.last("RW_PWM_X")
    assert (duty, direction) == (409, 1)
    speed, tlm_duty, mode, status, _, _ = h.last("RW_TLM_X")
    assert (tlm_duty, mode, status) == (-409, MODE_DUTY, 0)


def test_speed_telemetry_is_the_filtered_encoder_speed(h):
    h.command(MODE_IDLE, 0)
    h.run(400, counts_per_tick=100)            # 100 counts / 5 ms = 292.97 rpm
    lsb = h.cat["RW_TLM_X"].signal("SPEED").scale
    assert abs(h.last("RW_TLM_X")[0] * lsb - 100 * COUNT_RPM) <= lsb


def test_the_dbc_speed_scale_is_the_firmware_telemetry_format(catalogue):
    """The firmware sends SPEED in Q(TLM_SPEED_Q) counts per 5 ms and REF in 0.5 rpm; the DBC must say so."""
    for a in "XYZ":
        spec = catalogue[f"RW_TLM_{a}"]
        assert spec.signal("SPEED").scale == COUNT_RPM / 2 ** TLM_SPEED_Q and spec.signal("SPEED").unit == "rpm"
        assert spec.signal("REF").scale == 0.5 and spec.signal("REF").unit == "rpm"
        # the field spans the filter's whole range, -2048 .. 2047 counts per 5 ms (+-6000 rpm)
        assert spec.signal("SPEED").raw_min <= -2048 << TLM_SPEED_Q and spec.signal("SPEED").raw_max >= 2047 << TLM_SPEED_Q


def test_telemetry_resolves_a_speed_change_smaller_than_half_an_rpm(h):
    """Two wheel speeds 1/13 count per 5 ms apart (0.225 rpm, under the old 0.5 rpm LSB, which read both
    as 293.0 rpm) read apart by that much at the OBC: firmware, RW_TLM frame, its checks, the driver."""
    drv = WheelDriver(h.cat, axes=("X",))
    handle = drv.subscriptions()["RW_TLM_X"]
    spec = h.cat["RW_TLM_X"]

    def mean_speed_rpm(extra_count_every: int) -> float:
        h.run(2000, counts_per_tick=100, extra_count_every=extra_count_every)   # 10 s: settled
        h.sent.clear()
        h.run(20 * 26, counts_per_tick=100, extra_count_every=extra_count_every)
        rpm = []                 # 26 frames, 20 ticks apart: each phase of the 13-tick pattern twice
        for m in h.sent:
            if m.arbitration_id == spec.frame_id:
                handle(spec.decode(bytes(m.data)))
                rpm.append(drv.telemetry["X"].speed_rpm)
        assert len(rpm) == 26
        return sum(rpm) / len(rpm)

    h.command(MODE_IDLE, 0)
    slow, fast = mean_speed_rpm(0), mean_speed_rpm(13)
    assert slow == pytest.approx(100 * COUNT_RPM, abs=0.01)
    assert fast - slow == pytest.approx(COUNT_RPM / 13, abs=0.02)


def test_speed_mode_drives_towards_the_reference(h):
    h.command(MODE_SPEED, 2000)               # 1000 rpm, wheel at rest
    h.run(20 * 4 + 1)                         # the I-P law ramps the duty, ~300 counts per period
    assert h.last("RW_PWM_X")[:2] == (1023, 0)  # far below: full positive duty
    assert h.rwc.status & 1                     # saturated flag


def test_torque_mode_ramps_the_reference_exactly(h):
    h.command(MODE_TORQUE, 1000)              # 1 mNm on 88.1e-6 kg m^2: 11.35 rad/s^2
    h.run(20 * 10 + 1)                        # speed tasks at ticks 0, 20, ..., 200: 11 periods = 1.1 s
    ref_rpm = h.rwc.ref * 375 / 2 ** 22 / 2
    assert ref_rpm == pytest.approx(1e-3 / 88.1e-6 * 1.1 * 60 / (2 * 3.141592653589793), rel=1e-6)


def test_out_of_range_setpoint_is_refused_and_flagged(h):
    h.command(MODE_DUTY, 200)
    h.command(MODE_DUTY, 1024)
    h.command(MODE_TORQUE, 5001)
    assert h.rwc.rejected_commands == 2 and h.rwc.setpoint == 200
    h.run(21)
    assert h.last("RW_TLM_X")[3] & STATUS_CMD_REJECTED


def test_command_timeout_falls_back_to_idle(h):
    h.command(MODE_DUTY, 300)
    h.run(CMD_TIMEOUT_TICKS + 41)
    assert h.rwc.mode == MODE_IDLE and h.rwc.duty == 0
    assert h.last("RW_TLM_X")[3] & STATUS_CMD_TIMEOUT


def test_silent_encoder_stops_closed_loop_drive(h):
    h.command(MODE_SPEED, 2000)
    h.run(21)
    h.run(40, encoder=False)
    assert h.rwc.duty == 0
    assert h.last("RW_TLM_X")[3] & STATUS_ENCODER_FAULT
    h.run(40)                                  # encoder back: drive resumes, flag clears
    assert h.rwc.duty > 0 and not h.last("RW_TLM_X")[3] & STATUS_ENCODER_FAULT


def test_heartbeat_every_second(h):
    h.run(401)
    spec = h.cat["HB_RWC_X"]
    assert sum(m.arbitration_id == spec.frame_id for m in h.sent) == 3   # ticks 0, 200, 400


@pytest.mark.parametrize("sp", [12000, -12000, 7777, 2000, 1, 0])
def test_reference_telemetry_is_the_speed_setpoint_in_half_rpm(h, sp):
    """RW_TLM REF is in 0.5 rpm, the unit of the RW_CMD speed setpoint it comes from: the reference
    of a speed command reads back as that setpoint, over the whole +-6000 rpm range."""
    h.command(MODE_SPEED, sp)
    h.run(21)
    ref_raw = h.last("RW_TLM_X")[REF]
    assert ref_raw == sp and ref_raw * h.cat["RW_TLM_X"].signal("REF").scale == sp / 2


def test_reference_telemetry_in_torque_mode_is_the_ramped_reference_in_half_rpm(h):
    """REF = the Q16 reference in counts per 5 ms, in rpm (COUNT_RPM per count), in 0.5 rpm LSB,
    rounded to nearest: after 1 s of ramp at 5 mN m (about 1080 half-rpm, a reference no setpoint gave)."""
    h.command(MODE_TORQUE, 5000)
    h.run(20 * 9 + 1)                         # 10 periods, within the 1 s command timeout
    exact = h.rwc.ref / 2 ** 16 * COUNT_RPM / h.cat["RW_TLM_X"].signal("REF").scale
    assert 1000 < exact != int(exact) and h.last("RW_TLM_X")[REF] == math.floor(exact + 0.5)
