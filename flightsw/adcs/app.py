"""The ADCS application on the OBC: the component facade that wires the stages (docs/adcs-pipeline.md).

Runs as a bus node in the flight host, after the drivers (which keep the latest frames), as two
rate groups (flightsw/scheduler.py) calling the stages of flightsw/adcs/stages/ in order; the stages
hand each other frozen records (stages/records.py) and each actuator command has one writer:

* ``adcs_1hz``, the estimator cycle, released at tick 190 of each 200-tick magnetic period (the
  magnetometer samples of the coil-free window, ticks 160 and 180, are in) and spread over the ticks
  up to 199 (``cycle``), its torquer commands leaving to act from the next period start:
  1. inputs (stages/inputs.py): every driver read once into ``CycleInputs``;
  2. estimation (stages/estimation.py): every valid sample since the last fused at its own time by
     the EKF (started by the q-method), the estimate seeding the 10 Hz propagator;
  3. FDIR and mode (stages/mode.py): FDIR's detectors (fdir.py), the mode state machine (modes.py),
     one ``ModeDecision``;
  4. magnetic control (stages/magnetic.py): B-dot in SAFE, momentum dumping in eclipse; the wheels
     held in SAFE and while a pointing mode has no estimate (stages/wheel_command.py);
  5. the coils' on-times sent (stages/coil_command.py) and the telemetry published (telemetry.py).
* ``adcs_10hz``, attitude control (``control_step``, ticks 18, 38, ...: its wheel torques leave with
  the next 100 ms RW_CMD): the attitude and rate propagated from the last estimate by the conserved
  momentum (flightsw/adcs/estimation/momentum_propagator.py), the mode's reference sampled once
  (stages/attitude_reference.py), quaternion feedback cancelling the known and estimated external
  torque (stages/attitude.py), flown by the wheel command owner.  NOMINAL tracks the Sun, IMAGING
  flies the forward-motion compensated nadir, TARGET a ground point.
  With CTRL_FAST = 0 control runs in the 1 Hz cycle instead (the earlier design, kept for comparison).

Parameters, telemetry, events and commands are declared in flightsw/adcs/dictionary.py (F Prime
style, flightsw/component.py); the command handlers are here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from bus.contract import MAGNETIC_PERIOD_TICKS, TICK_S, WHEEL_COMMAND_TICKS
from bus.nodes import AXES
from flightsw.adcs import dictionary
from flightsw.adcs.control import reference as ref
from flightsw.adcs.modes import SAFE, Window
from flightsw.adcs.onboard.field import OnboardField
from flightsw.adcs.onboard.orbit import OnboardOrbit
from flightsw.adcs.onboard.sun import OnboardSun
from flightsw.adcs.stages.attitude import AttitudeControlStage
from flightsw.adcs.stages.attitude_reference import AttitudeReference
from flightsw.adcs.stages.coil_command import CoilCommandOwner
from flightsw.adcs.stages.estimation import EstimationStage
from flightsw.adcs.stages.inputs import InputStage
from flightsw.adcs.stages.magnetic import MagneticControl
from flightsw.adcs.stages.mode import ModeStage
from flightsw.adcs.stages.wheel_command import WheelCommandOwner
from flightsw.adcs.telemetry import AdcsTelemetry, publish
from flightsw.component import CommandRefused, Component
from flightsw.mtq.on_time import OnTimeParams
from flightsw.scheduler import Scheduler

DEG = math.pi / 180.0
PERIOD_TICKS = MAGNETIC_PERIOD_TICKS     # 1 s magnetic control period (bus/contract.py)
CYCLE_PHASE = 190             # after the coil-free magnetometer sample of tick 180 has arrived
CYCLE_DEADLINE = PERIOD_TICKS - 1        # its commands must be set when the drivers send them (tick 199)
CONTROL_TICKS = WHEEL_COMMAND_TICKS      # attitude control once per wheel command (100 ms)
CONTROL_PHASE = CONTROL_TICKS - 2        # a tick before the wheel driver sends RW_CMD


@dataclass
class AdcsConfig:
    """What the ADCS is built with (uploaded, not tunable in flight): orbit elements, mass
    properties, the torquer data sheet and the schedule of pointing windows."""
    tle_line1: str
    tle_line2: str
    epoch_utc: object = None
    inertia_kgm2: tuple[float, float, float] = (0.40, 0.45, 0.30)
    max_dipole_am2: float = 2.0
    windows: tuple[Window, ...] = ()


class AdcsApp(AdcsTelemetry, Component):
    """The component facade: the dictionary's parameters, channels, events and commands, and the
    two rate groups that run the stages (flightsw/adcs/stages/) in order."""
    PARAMS, CHANNELS, EVENTS, COMMANDS = dictionary.PARAMS, dictionary.CHANNELS, dictionary.EVENTS, dictionary.COMMANDS

    def __init__(self, catalogue, config: AdcsConfig, drivers: dict,
                 params: dict[str, float] | None = None) -> None:
        super().__init__(params)
        p = self.params
        self.name = "OBC ADCS"
        self.cfg = config
        self.d = drivers                      # wheel, mag, css, fss, str, mtq, hb
        self.orbit = OnboardOrbit(config.tle_line1, config.tle_line2, config.epoch_utc)
        self.field = OnboardField(self.orbit)
        self.sun = OnboardSun(self.orbit, margin_deg=p["ECLIPSE_MARGIN_DEG"])
        self.inertia = np.diag(config.inertia_kgm2)
        # the pipeline, in the order it runs
        self.inputs = InputStage(drivers, self.orbit, self.field, self.sun, p)
        self.estimation = EstimationStage(self.inertia, self.field, self.inputs.wheel_h, p, self.emit)
        self.mode_stage = ModeStage(p, config.windows, self.sun, self.emit)
        self.reference = AttitudeReference(self.orbit, self.sun, self.mode_stage.modes)
        self.control = AttitudeControlStage(p, self.reference)
        self.magnetic = MagneticControl(p, self.sun)
        self.wheels = WheelCommandOwner(drivers["wheel"])
        self.coils = CoilCommandOwner(drivers["mtq"], OnTimeParams(max_dipole_am2=config.max_dipole_am2))
        self.scheduler = Scheduler()
        self.scheduler.add("adcs_1hz", 1.0, CYCLE_PHASE, CYCLE_DEADLINE - CYCLE_PHASE).tasks.append(self.cycle)
        self.scheduler.add("adcs_10hz", 1.0 / (CONTROL_TICKS * TICK_S), CONTROL_PHASE).tasks.append(self.control_step)
        self.tick = 0
        self.cycles = 0
        self.last_cycle_tick: int | None = None     # release tick of the last finished cycle

    # ------------------------------------------------------------------ the stages' state, by name
    @property
    def ekf(self):
        return self.estimation.ekf

    @property
    def modes(self):
        return self.mode_stage.modes

    @property
    def fdir(self):
        return self.mode_stage.fdir

    @property
    def t_s(self) -> float:
        return self.tick * TICK_S

    @property
    def estimate_time_s(self) -> float | None:
        """Onboard time of the estimate in Q_EST / W_EST (its last fused sample), None before one."""
        return self.estimation.estimate_time_s

    def reference_at(self, t: float, mode: str | None = None) -> ref.Reference | None:
        """The target attitude and rate of ``mode`` (default: the current mode) at onboard time ``t``
        s: the continuous reference the controller samples and the mission metrics are measured
        against. None in SAFE (no attitude target)."""
        return self.reference.at(t, self.modes.mode if mode is None else mode)

    # ------------------------------------------------------------------ node protocol
    def subscriptions(self):
        return {}

    def on_sync(self, tick: int, send) -> None:
        self.tick = tick
        self.scheduler.run(tick)

    # ------------------------------------------------------------------ commands
    def command(self, name: str, args: tuple[float, ...] = (), mode: str | None = None) -> str:
        try:
            result = super().command(name, args, self.modes.mode if mode is None else mode)
        except CommandRefused as exc:
            self.emit(self.t_s, "COMMAND", name=name, result=f"refused: {exc}")
            raise
        self.emit(self.t_s, "COMMAND", name=name, result=result)
        return result

    def cmd_set_mode(self, mode: float) -> str:
        try:
            return f"mode {self.mode_stage.request(self.t_s, int(mode))}"
        except ValueError as exc:
            raise CommandRefused(str(exc)) from None

    def cmd_clear_faults(self) -> str:
        self.fdir.clear(self.t_s)
        return "cleared"

    def cmd_set_target(self, lat: float, lon: float) -> str:
        self.set_param("TARGET_LAT_DEG", lat)
        self.set_param("TARGET_LON_DEG", lon)
        return f"target {lat:.4f} {lon:.4f}"

    def cmd_wheel_test(self, axis: float, rpm: float) -> str:
        if self.d["wheel"].telemetry[AXES[int(axis)]].tick < 0:
            raise CommandRefused("no wheel telemetry yet")
        self.wheels.request_test(AXES[int(axis)], rpm)
        return f"wheel {AXES[int(axis)]} to {rpm:g} rpm"

    def cmd_torquer_test(self, axis: float, counts: float) -> str:
        c = [0, 0, 0]
        c[int(axis)] = int(counts)
        self.coils.request_test(tuple(c))
        return f"coil {AXES[int(axis)]} {int(counts) * 10} ms next period"

    # ------------------------------------------------------------------ the rate groups
    def _apply_params(self) -> None:
        """Parameters take effect at the next cycle, whoever set them (scenario, ground link)."""
        self.mode_stage.apply_params()
        self.inputs.apply_params(self.params)
        self.sun.margin_rad = self.params["ECLIPSE_MARGIN_DEG"] * DEG
        self.magnetic.apply_params()

    def _fly(self, tick: int, mode: str, q: np.ndarray, w: np.ndarray, w_speed: np.ndarray, period_s: float) -> None:
        """Attitude control on ``q``, ``w`` at ``tick``, flown by the wheels."""
        est = self.estimation
        out = self.control.step(tick * TICK_S, mode, q, w, w_speed, period_s, est.mass_model(),
                                est.propagator.torque_i)
        self.wheels.fly(out, bool(self.params["WHEEL_TORQUE_MODE"]))

    def control_step(self, tick: int) -> None:
        """The 10 Hz attitude control (CTRL_FAST): the estimate propagated to now by momentum."""
        est = self.estimation
        if not self.params["CTRL_FAST"] or self.modes.mode == SAFE or not est.propagator.seeded:
            return
        w_speed, _ = self.inputs.wheel_speeds()
        q, w = est.propagator.advance(tick * TICK_S, self.inputs.wheel_h.at)
        self._fly(tick, self.modes.mode, q, w, w_speed, CONTROL_TICKS * TICK_S)

    def cycle(self, tick: int) -> Iterator[None]:
        """The 1 Hz cycle as steps: the scheduler runs one per tick from tick 190, the rest at tick
        199 (flightsw/scheduler.py). The first step takes every input from the drivers; the others
        work on that snapshot and the stages' own state only, so the result is the same whichever
        ticks they run on (lockstep or real time)."""
        self.cycles += 1
        self._apply_params()
        est = self.estimation
        x = self.inputs.read(tick, self.params, self.fdir.state.excluded, est.ekf_tick)
        yield
        gated = yield from est.run(x, self.modes.mode, self.coils.dipole_eff)
        if gated is not None:
            self.tlm["GATED"] = gated
        self.tlm["EKF_HEALTH"] = est.ekf.health_reason
        d = self.mode_stage.decide(x, est)
        yield
        dipole = self.magnetic.dipole(x, d, self.fdir.state.excluded)
        if not self.wheels.cycle(x, d) and not self.params["CTRL_FAST"]:
            self._fly(tick, d.mode, d.q_est, d.w_est, x.w_speed, PERIOD_TICKS * TICK_S)
        yield
        on = self.coils.send(dipole, d.mode)
        publish(self.tlm, x, d, on, self.wheels.flown, est.ekf, self.modes.submode, self.sun.eclipse(x.t),
                {a: f.friction_nm for a, f in self.inputs.friction.items()})
        self.last_cycle_tick = tick
