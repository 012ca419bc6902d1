"""The reaction wheel controller node (one per wheel): modes, frames, fault flags. Integer only.

Frames: receives RW_ENC_<axis> (12-bit angle, every 5 ms) and RW_CMD_<axis> (from the OBC);
sends RW_PWM_<axis> (10-bit duty + direction) and RW_TLM_<axis> every 100 ms, HB_RWC_<axis> every 1 s.
With SecOC on (``secoc_config``, bus/secoc.py) RW_PWM goes out as RW_PWM_<axis>_AUTH; the host checks
the RW_CMD_<axis>_AUTH it receives and hands over the same fields.

Modes (RW_CMD MODE, SETPOINT raw units):
    idle    0 duty, the wheel coasts
    duty    open loop, SETPOINT in PWM counts (|sp| <= 1023)
    speed   SETPOINT in 0.5 rpm (|sp| <= 12000, the 6000 rpm aliasing limit)
    torque  SETPOINT in uNm (|sp| <= 5000): the reference ramps at N Tw / Iw per 100 ms
            (ESL practice, docs/reference.md), carried exactly with the division remainder.
Faults: no valid command for 1 s -> idle + STATUS 2; encoder silent 20 ms or VALID = 0 -> duty 0
in the closed-loop modes + STATUS 4; a setpoint out of range for its mode is refused + STATUS 8;
STATUS 1 while the speed loop saturates.

Units: speed in Q16 counts per 5 ms; 0.5 rpm = 64/375 counts per 5 ms, exactly
(1 count / 5 ms = 60 / (4096 * 0.005) rpm = 2.9296875 rpm).

Telemetry (RW_TLM): SPEED is the filter state rounded from Q16 to Q``TLM_SPEED_Q`` = Q8 counts per
5 ms, LSB 2.9296875 / 256 = 0.0114 rpm (0.106 uN m s of rotor momentum; it was 0.5 rpm, 4.6 uN m s).
Why Q8: the filter holds Q16 and is exact to 10 Q16 LSB (speed_filter.py), so anything down to
~Q12 would still be resolution the filter has; the frame is the limit: its 20 free bits for SPEED
must span +-2048 counts per 5 ms (+-6000 rpm, the aliasing limit), 2048 * 2**8 = 2**19. It is a
shift, no division, and the DBC's SPEED scale is that LSB (a test holds the two equal). REF stays
in 0.5 rpm, the unit of the RW_CMD speed setpoint it comes from.
"""
from __future__ import annotations

from bus import secoc
from bus.catalogue import Catalogue
from bus.contract import (HB_OPERATIONAL, HEARTBEAT_TICKS, TICK_MS, TICKS_PER_S, WHEEL_LOOP_TICKS,
                          WHEEL_SPEED_LIMIT_HALF_RPM, WHEEL_TORQUE_LIMIT_UNM)
from bus.transmitter import Transmitter, heartbeat_transmitter
from flightsw.fixedpoint import saturate_sym, shift_round, div_round
from flightsw.wheel.encoder import Encoder
from flightsw.wheel.speed_filter import Q, SpeedFilter
from flightsw.wheel.speed_loop import DUTY_MAX, SpeedLoop

MODE_IDLE, MODE_DUTY, MODE_SPEED, MODE_TORQUE = 0, 1, 2, 3
STATUS_SATURATED, STATUS_CMD_TIMEOUT, STATUS_ENCODER_FAULT, STATUS_CMD_REJECTED = 1, 2, 4, 8
SETPOINT_LIMIT = {MODE_IDLE: 0, MODE_DUTY: DUTY_MAX, MODE_SPEED: WHEEL_SPEED_LIMIT_HALF_RPM,   # bus/contract.py
                  MODE_TORQUE: WHEEL_TORQUE_LIMIT_UNM}

SPEED_LOOP_TICKS = WHEEL_LOOP_TICKS   # 100 ms (RW_PWM / RW_TLM cycle, bus/contract.py)
CMD_TIMEOUT_TICKS = TICKS_PER_S       # 1 s without a valid command
ENCODER_TIMEOUT_MS = 20       # without an encoder sample: encoder fault
ENCODER_TIMEOUT_TICKS = ENCODER_TIMEOUT_MS // TICK_MS   # 4

HALF_RPM_TO_Q16_NUM, HALF_RPM_TO_Q16_DEN = 1 << 22, 375    # q16 = sp * 2**22 / 375
TLM_SPEED_Q = 8               # RW_TLM SPEED: Q8 counts per 5 ms (0.0114 rpm), see above
# torque ramp per 100 ms, Q16 counts/5 ms per uNm: 0.1 s * 1e-6 / Iw * 4096 * 0.005 / (2 pi) * 2**16
# with Iw in 1e-9 kg m^2 and 2 pi = 710 / 113 (error 8.5e-8): N * 2048 * 2**16 * 113 / (710 * Iw)
ROTOR_INERTIA_NKGM2 = 88100   # 88.1e-6 kg m^2 (docs/reference.md), a firmware parameter
TORQUE_RAMP_NUM = 2048 * (1 << 16) * 113
TORQUE_RAMP_DEN_PER_NKGM2 = 710


class WheelController:
    """Firmware of one wheel controller. ``on_sync`` runs the 5 ms and 100 ms tasks."""

    def __init__(self, catalogue: Catalogue, axis: str, rotor_inertia_nkgm2: int = ROTOR_INERTIA_NKGM2,
                 loop_phase: int = 0, secoc_config: secoc.SecOcConfig | None = None) -> None:
        self.axis = axis
        self.name = f"RWC_{axis}"
        self._pwm = secoc.sender(catalogue, f"RW_PWM_{axis}", secoc_config)
        self._tlm = Transmitter(catalogue[f"RW_TLM_{axis}"])
        self._pwm.spec.expect_payload("DUTY", "DIR")
        self._tlm.spec.expect_payload("SPEED", "DUTY", "MODE", "STATUS", "REF")
        self._enc_fields = catalogue[f"RW_ENC_{axis}"].getter("ANGLE", "VALID", "COUNTER")
        self._cmd_fields = catalogue[f"RW_CMD_{axis}"].getter("MODE", "SETPOINT")
        self._hb = heartbeat_transmitter(catalogue[f"HB_RWC_{axis}"])
        self._ramp_den = TORQUE_RAMP_DEN_PER_NKGM2 * rotor_inertia_nkgm2
        self._phase = loop_phase
        self.encoder = Encoder()
        self.filter = SpeedFilter()
        self.loop = SpeedLoop()
        self.mode = MODE_IDLE
        self.setpoint = 0
        self.ref = 0                 # Q16 counts per 5 ms
        self._ramp_rem = 0
        self.duty = 0
        self.status = 0
        self.tick = 0
        self._last_cmd_tick = None
        self._enc_pending = None
        self._enc_age = 0
        self.rejected_commands = 0

    def subscriptions(self):
        return {f"RW_ENC_{self.axis}": self._on_encoder, f"RW_CMD_{self.axis}": self._on_command}

    # --- frame handlers ---------------------------------------------------------------------
    def _on_encoder(self, fields: tuple) -> None:
        self._enc_pending = fields          # read by the encoder task on the next SYNC

    def _on_command(self, fields: tuple) -> None:
        mode, setpoint = self._cmd_fields(fields)
        if setpoint > SETPOINT_LIMIT[mode] or setpoint < -SETPOINT_LIMIT[mode]:
            self.rejected_commands += 1
            self.status |= STATUS_CMD_REJECTED
            return
        self.status &= ~(STATUS_CMD_REJECTED | STATUS_CMD_TIMEOUT)
        self._last_cmd_tick = self.tick
        if mode != self.mode:
            self.loop.reset(self.filter.y, self.duty)
            self.ref, self._ramp_rem = self.filter.y, 0
        self.mode, self.setpoint = mode, setpoint

    # --- tasks ------------------------------------------------------------------------------
    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        self._encoder_task()
        if tick % SPEED_LOOP_TICKS == self._phase:
            self._speed_task(send)
        if tick % HEARTBEAT_TICKS == self._phase:
            send(self._hb.frame(HB_OPERATIONAL))

    def _encoder_task(self) -> None:
        sample, self._enc_pending = self._enc_pending, None
        if sample is None:
            self._enc_age += 1
            return
        angle, valid, counter = self._enc_fields(sample)
        if not valid:
            self._enc_age += 1
            return
        self._enc_age = 0
        delta = self.encoder.update(angle, counter)
        if delta is not None:
            self.filter.update(delta)

    def _speed_task(self, send) -> None:
        if self._last_cmd_tick is not None and self.mode != MODE_IDLE and \
                self.tick - self._last_cmd_tick > CMD_TIMEOUT_TICKS:
            self.mode, self.setpoint = MODE_IDLE, 0
            self.status |= STATUS_CMD_TIMEOUT
        encoder_ok = self._enc_age <= ENCODER_TIMEOUT_TICKS
        self.status = self.status | STATUS_ENCODER_FAULT if not encoder_ok else self.status & ~STATUS_ENCODER_FAULT
        y = self.filter.y
        mode = self.mode
        if mode == MODE_DUTY:
            self.duty = self.setpoint
        elif mode == MODE_SPEED or mode == MODE_TORQUE:
            if mode == MODE_SPEED:
                self.ref = div_round(self.setpoint * HALF_RPM_TO_Q16_NUM, HALF_RPM_TO_Q16_DEN)
            else:
                num = self.setpoint * TORQUE_RAMP_NUM + self._ramp_rem
                step = num // self._ramp_den
                self._ramp_rem = num - step * self._ramp_den
                limit = div_round(SETPOINT_LIMIT[MODE_SPEED] * HALF_RPM_TO_Q16_NUM, HALF_RPM_TO_Q16_DEN)
                self.ref = saturate_sym(self.ref + step, limit)
            if encoder_ok:
                self.duty = self.loop.update(self.ref, y)
            else:
                self.duty = 0
                self.loop.reset(y, 0)
        else:
            self.duty = 0
        self.status = self.status | STATUS_SATURATED if self.loop.saturated and mode >= MODE_SPEED \
            else self.status & ~STATUS_SATURATED
        duty = self.duty
        secoc.send_frame(send, self._pwm, -duty if duty < 0 else duty, 1 if duty < 0 else 0)
        send(self._tlm.frame(shift_round(y, Q - TLM_SPEED_Q), duty, mode, self.status,
                             shift_round(self.ref * 375, 22)))
