"""The one writer of the ADCS's wheel commands (the RW_CMD setpoints the wheel driver sends).

Every wheel setpoint of the ADCS application is set here, from one of two sources:

    flying   a ``ControlOutput`` of the attitude control stage: the wheel torques, clipped to
             +-WHEEL_TORQUE_MAX_NM (WHEEL_TORQUE_MODE 1), or the speed commands (0)
    holding  in SAFE, and in a pointing mode's cycles without an estimate: each wheel held at a
             speed, the one it had when SAFE began (or, without one, when its telemetry first came;
             in a pointing mode: its speed now), or WHEEL_TEST's speed for it while SAFE lasts

A test (tests/flightsw/adcs/stages/test_one_writer.py) fails when any other flight module sets a
wheel setpoint.
"""
from __future__ import annotations

import numpy as np

from bus.nodes import AXES
from flightsw.adcs.modes import SAFE
from flightsw.adcs.stages.records import ControlOutput, CycleInputs, ModeDecision

WHEEL_TORQUE_MAX_NM = 5e-3    # the wheel torque commanded at most (docs/reference.md: 5 mN m)


class WheelCommandOwner:
    def __init__(self, driver) -> None:
        self.driver = driver
        self.flown: ControlOutput | None = None      # the control output the wheels fly; None while held
        self._hold_rpm: list[float] | None = None
        self._test_rpm: dict[str, float] = {}

    def request_test(self, axis: str, rpm: float) -> None:
        """WHEEL_TEST: ``axis`` to ``rpm`` over the SAFE hold, until SAFE ends."""
        self._test_rpm[axis] = float(rpm)

    def fly(self, out: ControlOutput, torque_mode: bool) -> None:
        """The wheels to a control step's command."""
        cmd = out.command
        for i, a in enumerate(AXES):
            if torque_mode:
                self.driver.set(a, "torque", float(np.clip(cmd.wheel_torque_nm[i], -WHEEL_TORQUE_MAX_NM,
                                                           WHEEL_TORQUE_MAX_NM)))
            else:
                self.driver.set(a, "speed", float(cmd.wheel_speed_ref_rpm[i]))
        self.flown = out

    def cycle(self, x: CycleInputs, d: ModeDecision) -> bool:
        """The 1 Hz cycle's part: holds the wheels while no control step may fly them (SAFE, or no
        estimate); returns whether it did."""
        safe = d.mode == SAFE
        if d.entered_safe:
            self._hold_rpm = [x.rpm[a] for a in AXES]
        if not safe:
            self._test_rpm.clear()                 # a WHEEL_TEST ends with SAFE
        if not (safe or d.q_est is None):
            return False
        if (self._hold_rpm is None or not safe) and x.wheels_reporting:
            self._hold_rpm = [x.rpm[a] for a in AXES]      # where they are now
        if self._hold_rpm is not None:
            for i, a in enumerate(AXES):
                self.driver.set(a, "speed", self._test_rpm.get(a, self._hold_rpm[i]))
        self.flown = None
        return True
