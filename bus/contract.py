"""The timing and scale contract both sides of the bus share, read from the catalogue (bus/adcs.dbc).

One owner: every module of ``flightsw/`` and ``plant/`` takes these names from here instead of
writing 200, 0.005, 80 or 1023 again. Each number is read from the DBC and checked at import
(a clear error if the DBC breaks the rule), so a change to the catalogue moves both sides at once.

Timing, from ``GenMsgCycleTime`` (ms):
    TICK_MS = SYNC's cycle (5 ms, the base tick carried by SYNC), TICK_S = TICK_MS / 1000 s,
    TICKS_PER_S = 1000 / TICK_MS (200).
    ``cycle_ticks(frame)`` = the frame's cycle / TICK_MS: a whole number of ticks, or an error.
    WHEEL_COMMAND_TICKS = RW_CMD_* cycle (20 ticks = 100 ms): the OBC's wheel command and keep-alive.
    WHEEL_LOOP_TICKS = RW_PWM_* / RW_TLM_* cycle (20 ticks): the wheel controller's speed loop.
    MAGNETIC_PERIOD_TICKS = MTQ_CMD cycle (200 ticks = 1 s): one torquer command per period,
    latched by the torquer at the period start; MAGNETIC_PERIOD_S the same in seconds.
    HEARTBEAT_TICKS = HB_* cycle (200 ticks = 1 s), the same for every node.
Heartbeat states: the ``STATE`` value table of the HB_* frames (CANopen NMT):
    HB_BOOT 0, HB_STOPPED 4, HB_OPERATIONAL 5, HB_PREOPERATIONAL 127.
Coil window, from MTQ_CMD ``ON_X`` (scale ms per count, [min|max] in ms):
    ON_TIME_LSB_MS = 10 ms per count (ON_TIME_LSB_S in s), MAX_ON_COUNTS = 80 counts: a coil is on
    for at most MAX_ON_COUNTS * ON_TIME_LSB_MS = 800 ms from the period start, so ticks
    [COIL_FREE_START_TICKS, MAGNETIC_PERIOD_TICKS) = [160, 200) are coil-free for the magnetometer.
PWM: PWM_FULL_SCALE = RW_PWM_* ``DUTY`` raw maximum (1023 = full duty; the DBC scale is 1/1023).
Wheel encoder, from RW_ENC_* ``ANGLE``: ENCODER_BITS = its length (12), ENCODER_COUNTS = 2**12 = 4096
counts a turn (the DBC scale, 360/4096 deg, checked).
Wheel command limits, |SETPOINT| by RW_CMD_* MODE (the frame's comment states the unit and limit of
each mode; its numbers are read and checked against the signals):
    duty: PWM_FULL_SCALE counts; speed: WHEEL_SPEED_LIMIT_HALF_RPM = SETPOINT's raw maximum (12000) in
    the setpoint's 0.5 rpm, i.e. WHEEL_SPEED_LIMIT_RPM = 6000 rpm, checked to be the encoder's aliasing
    limit, half a turn per tick = 60 / (2 TICK_S) rpm; torque: WHEEL_TORQUE_LIMIT_UNM = 5000 uN m.

Every part of a run reads TICK_S (or TICKS_PER_S) from here; no tick is passed around.
``check_tick_s(tick_s)``: a tick given from outside (an older scenario's ``[scenario] tick_s``,
tools/scenario.py) must be this tick. The wheel firmware's units (counts per tick), its 100 ms
loop, the rate groups and the torquer's 10 ms on-time grid are all counted in 5 ms ticks; at
another tick the OBC would command the torquer off its latch (at 2.5 ms, every 0.5 s against a
1 s latch).
"""
from __future__ import annotations

import math
import re
from fractions import Fraction

from bus.catalogue import default_catalogue
from bus.integrity import RESYNC_FRAMES  # noqa: F401  (time frames in a row that re-synchronise: contract.h)
from bus.nodes import AXES

_DB = default_catalogue().db


def _cycle_ms(name: str) -> int:
    cycle = _DB.get_message_by_name(name).cycle_time
    if not cycle:
        raise ValueError(f"bus/adcs.dbc: {name} has no GenMsgCycleTime; the timing contract needs it")
    return int(cycle)


TICK_MS: int = _cycle_ms("SYNC")
TICK_S: float = TICK_MS / 1000.0
if 1000 % TICK_MS:
    raise ValueError(f"bus/adcs.dbc: SYNC cycle {TICK_MS} ms does not divide 1 s")
TICKS_PER_S: int = 1000 // TICK_MS


def cycle_ticks(name: str) -> int:
    """Ticks between two frames ``name`` (its DBC ``GenMsgCycleTime`` / TICK_MS), a whole number."""
    cycle = _cycle_ms(name)
    if cycle % TICK_MS:
        raise ValueError(f"bus/adcs.dbc: {name} cycle {cycle} ms is not a whole number of {TICK_MS} ms ticks")
    return cycle // TICK_MS


def _same(names: list[str]) -> int:
    """The one cycle, in ticks, of frames that must share it."""
    cycles = {n: cycle_ticks(n) for n in names}
    if len(set(cycles.values())) != 1:
        raise ValueError(f"bus/adcs.dbc: these frames must share one cycle time, found {cycles}")
    return next(iter(cycles.values()))


WHEEL_COMMAND_TICKS: int = _same([f"RW_CMD_{a}" for a in AXES])
WHEEL_LOOP_TICKS: int = _same([f"RW_{f}_{a}" for f in ("PWM", "TLM") for a in AXES])
MAGNETIC_PERIOD_TICKS: int = _same(["MTQ_CMD", "MTQ_TLM"])
MAGNETIC_PERIOD_S: float = MAGNETIC_PERIOD_TICKS * TICK_MS / 1000.0
HEARTBEAT_TICKS: int = _same([m.name for m in _DB.messages if m.name.startswith("HB_")])


def _states() -> dict[str, int]:
    tables = {}
    for m in _DB.messages:
        if m.name.startswith("HB_"):
            choices = m.get_signal_by_name("STATE").choices or {}
            tables[m.name] = {str(v): int(k) for k, v in choices.items()}
    first = next(iter(tables.values()))
    if any(t != first for t in tables.values()):
        raise ValueError("bus/adcs.dbc: every HB_* STATE needs the same value table")
    return first


_HB = _states()
HB_BOOT: int = _HB["boot"]
HB_STOPPED: int = _HB["stopped"]
HB_OPERATIONAL: int = _HB["operational"]
HB_PREOPERATIONAL: int = _HB["pre-operational"]

_ON = default_catalogue()["MTQ_CMD"].signal("ON_X")
if _ON.unit != "ms" or _ON.offset != 0 or _ON.scale != int(_ON.scale):
    raise ValueError(f"bus/adcs.dbc: MTQ_CMD.ON_X is {_ON.scale} {_ON.unit!r} offset {_ON.offset}; "
                     "expected whole ms per count, no offset")
ON_TIME_LSB_MS: int = int(_ON.scale)
ON_TIME_LSB_S: float = ON_TIME_LSB_MS / 1000.0
MAX_ON_COUNTS: int = min(_ON.raw_max, -_ON.raw_min)
if (MAX_ON_COUNTS * ON_TIME_LSB_MS) % TICK_MS or MAX_ON_COUNTS * ON_TIME_LSB_MS >= MAGNETIC_PERIOD_TICKS * TICK_MS:
    raise ValueError(f"bus/adcs.dbc: {MAX_ON_COUNTS} x {ON_TIME_LSB_MS} ms of coil on-time must be whole ticks "
                     f"and leave a coil-free window in the {MAGNETIC_PERIOD_TICKS * TICK_MS} ms period")
COIL_FREE_START_TICKS: int = MAX_ON_COUNTS * ON_TIME_LSB_MS // TICK_MS

_DUTY = {default_catalogue()[f"RW_PWM_{a}"].signal("DUTY").raw_max for a in AXES}
if len(_DUTY) != 1:
    raise ValueError(f"bus/adcs.dbc: RW_PWM_* DUTY must share one full scale, found {sorted(_DUTY)}")
PWM_FULL_SCALE: int = _DUTY.pop()

_ANGLE = {(s.length, s.scale, s.offset, s.signed) for s in
          (default_catalogue()[f"RW_ENC_{a}"].signal("ANGLE") for a in AXES)}
if len(_ANGLE) != 1:
    raise ValueError(f"bus/adcs.dbc: RW_ENC_* ANGLE must share one layout, found {sorted(_ANGLE)}")
ENCODER_BITS, _angle_scale, _angle_offset, _angle_signed = _ANGLE.pop()
ENCODER_COUNTS: int = 1 << ENCODER_BITS
if _angle_signed or _angle_offset != 0 or _angle_scale * ENCODER_COUNTS != 360.0:
    raise ValueError(f"bus/adcs.dbc: RW_ENC_* ANGLE must be unsigned counts of 360/{ENCODER_COUNTS} deg, "
                     f"no offset; found scale {_angle_scale}, offset {_angle_offset}")

_LIMITS_TEXT = re.compile(r"duty counts of 1/(\d+) \(\|sp\| <= (\d+)\); speed ([\d.]+) rpm "
                          r"\(\|sp\| <= (\d+)\); torque 1 uNm \(\|sp\| <= (\d+)\)")


def _setpoint_limits() -> tuple[int, int]:
    """(speed limit in setpoint units, torque limit in uN m) as RW_CMD_X's comment (the Y and Z frames
    have its layout) and every RW_CMD_* SETPOINT range say."""
    words = _LIMITS_TEXT.search(_DB.get_message_by_name("RW_CMD_X").comment or "")
    if words is None:
        raise ValueError("bus/adcs.dbc: RW_CMD_X's comment must state each mode's SETPOINT limit as "
                         "'duty counts of 1/N (|sp| <= N); speed L rpm (|sp| <= S); torque 1 uNm (|sp| <= T)'")
    full, duty, lsb_rpm, speed, torque = words.groups()
    ranges = {(s.raw_min, s.raw_max) for s in (default_catalogue()[f"RW_CMD_{a}"].signal("SETPOINT") for a in AXES)}
    if int(full) != PWM_FULL_SCALE or int(duty) != PWM_FULL_SCALE:
        raise ValueError(f"bus/adcs.dbc: RW_CMD_X duty limit {duty} of 1/{full}, expected {PWM_FULL_SCALE} "
                         "(RW_PWM_* DUTY's full scale)")
    if ranges != {(-int(speed), int(speed))} or Fraction(lsb_rpm) * int(speed) != Fraction(60 * TICKS_PER_S, 2):
        raise ValueError(f"bus/adcs.dbc: RW_CMD_* speed limit {speed} x {lsb_rpm} rpm, SETPOINT ranges "
                         f"{sorted(ranges)}: expected the encoder's aliasing limit, {60 * TICKS_PER_S // 2} rpm, "
                         "as every SETPOINT's symmetric range")
    return int(speed), int(torque)


WHEEL_SPEED_LIMIT_HALF_RPM, WHEEL_TORQUE_LIMIT_UNM = _setpoint_limits()
WHEEL_SPEED_LIMIT_RPM: int = 60 * TICKS_PER_S // 2


def check_tick_s(tick_s: float, where: str = "tick_s") -> float:
    """``tick_s`` if it is the contract's tick, else ValueError saying why no other can be followed."""
    if isinstance(tick_s, bool) or not isinstance(tick_s, (int, float)) or not math.isclose(tick_s, TICK_S,
                                                                                            rel_tol=0, abs_tol=1e-12):
        raise ValueError(f"{where}: {tick_s!r}, expected {TICK_S} (the DBC's SYNC tick): the wheel firmware counts "
                         f"speed per {TICK_MS} ms tick, the rate groups, the {WHEEL_COMMAND_TICKS}-tick wheel "
                         f"command and the {MAGNETIC_PERIOD_TICKS}-tick torquer latch are counted in it")
    return float(tick_s)
