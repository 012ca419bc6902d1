"""Wheel controller node: modes, torque ramp, fault flags, frames it sends; each test runs on the
Python firmware and on the C firmware (flightsw/wheel/c/)."""
import pytest

from flightsw.wheel.controller import (CMD_TIMEOUT_TICKS, MODE_DUTY, MODE_IDLE, MODE_SPEED, MODE_TORQUE,
                                       STATUS_CMD_REJECTED, STATUS_CMD_TIMEOUT, STATUS_ENCODER_FAULT)
from flightsw.wheel.c import wheel_controller


class Harness:
    def __init__(self, catalogue, firmware):
        self.cat = catalogue
        self.rwc = wheel_controller(catalogue, "X", firmware)
        self.sent = []
        self.tick = 0
        self.angle = 0
        self.counter = 0

    def run(self, ticks, counts_per_tick=0, encoder=True):
        for _ in range(ticks):
            if encoder:
                self.angle = (self.angle + counts_per_tick) % 4096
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
    speed_half_rpm = h.last("RW_TLM_X")[0]
    assert abs(speed_half_rpm / 2 - 100 * 2.9296875) <= 0.5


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
