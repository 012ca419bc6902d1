"""Stage 2 of the 1 Hz cycle: the EKF fused with this cycle's samples, and the estimate handed on.

Every sample group of ``CycleInputs.meas`` is fused at its own time: the EKF is propagated to it
with the known torque (coils' m x B over the period, gravity gradient at the estimate: KNOWN_GG)
and the wheels' reaction from their measured momentum, then updated there (one scheduler step per
group). Before the EKF runs, the q-method starts it once two non-parallel vectors are available.
After the fusion the estimate seeds the momentum propagator that the 10 Hz control step flies
from (flightsw/adcs/estimation/momentum_propagator.py), with the mass model the EKF has learnt.

Reads: ``CycleInputs``, the coils' effective dipole of the period (the coil command owner).
Writes: its own EKF, propagator and the EKF's time; events EST_INIT.
"""
from __future__ import annotations

from typing import Callable, Iterator

import numpy as np

from bus.contract import TICK_S
from flightsw.adcs import quaternion as quat
from flightsw.adcs.estimation.static_attitude import q_method
from flightsw.adcs.estimation.ekf import Ekf
from flightsw.adcs.estimation.ekf_params import EkfParams
from flightsw.adcs.estimation.momentum_propagator import MomentumPropagator
from flightsw.adcs.estimation.wheel_momentum import WheelMomentumHistory
from flightsw.adcs.modes import IMAGING, TARGET
from flightsw.adcs.onboard.gravity_gradient import gravity_gradient_torque
from flightsw.adcs.stages.records import CycleInputs


def field_body_t(mag) -> np.ndarray:
    """The field in body axes from the latest coil-free magnetometer sample ``mag`` (T), zero without one."""
    return mag.b_sbc_nt * 1e-9 if mag is not None else np.zeros(3)


class EstimationStage:
    def __init__(self, inertia: np.ndarray, field, wheel_h: WheelMomentumHistory,
                 params: dict[str, float], emit: Callable) -> None:
        self.inertia, self.field, self.wheel_h, self.emit = inertia, field, wheel_h, emit
        self._params = params
        self.ekf = self._new_ekf()
        self.propagator = MomentumPropagator(inertia)
        self.ekf_tick: int | None = None          # tick of the estimate's last fused sample
        self._h_ekf = np.zeros(3)                 # the wheel momentum the EKF's state was propagated with
        self._known_torque = np.zeros(3)          # coils and gravity gradient, body axes, this cycle

    def _new_ekf(self) -> Ekf:
        p = self._params
        return Ekf(EkfParams(rate_random_walk_rad_s_sqrt_s=p["EKF_RATE_NOISE"],
                             torque_random_walk_nm_sqrt_s=p["EKF_TORQUE_NOISE"],
                             dipole_random_walk_am2_sqrt_s=p["EKF_DIPOLE_NOISE"],
                             inertia_random_walk_sqrt_s=p["EKF_J_NOISE"]))

    def reinitialise(self) -> None:
        """FDIR's response to a divergence: a new EKF (restarted by the q-method) and propagator."""
        self.ekf = self._new_ekf()
        self.ekf_tick = None
        self.propagator = MomentumPropagator(self.inertia)

    @property
    def estimate_time_s(self) -> float | None:
        """Onboard time of the estimate (its last fused sample), None before one."""
        return None if self.ekf_tick is None or not self.ekf.initialised else self.ekf_tick * TICK_S

    def mass_model(self) -> np.ndarray:
        """The inertia the control flies (kg m^2): the configured model with the moment errors the
        EKF's inertia states have learnt, to 0.1 % (so it changes only when they move)."""
        if not (self.ekf.initialised and self.ekf.has_inertia_states):
            return self.inertia
        return self.inertia + np.diag(np.diag(self.inertia) * np.round(self.ekf.inertia_error, 3))

    def run(self, x: CycleInputs, mode: str, dipole_eff: np.ndarray) -> Iterator[None]:
        """The cycle's fusion as scheduler steps; returns the number of gated measurements (None
        when the EKF did not run)."""
        p = self._params
        if self.ekf.initialised:
            quiet = mode in (IMAGING, TARGET)
            self.ekf.set_rate_noise(p["EKF_RATE_NOISE_POINTING" if quiet else "EKF_RATE_NOISE"])
        gated = yield from self._fuse(x, dipole_eff)
        if self.ekf.initialised:
            t_est = self.ekf_tick * TICK_S
            b_field = self._field_sbc_t(t_est)
            j = self.mass_model()
            if not np.array_equal(j, self.propagator.j):
                self.propagator.set_inertia(j)
            self.propagator.seed(t_est, self.ekf.q_bi, self.ekf.w_bi, self._h_ekf, self._known_torque + (
                self.ekf.torque_bias_nm if b_field is None else self.ekf.unmodelled_torque_nm(b_field)))
        return gated

    def _fuse(self, x: CycleInputs, dipole_eff: np.ndarray) -> Iterator[None]:
        ekf = self.ekf
        flat = [m for _, ms in x.meas for m in ms]
        if not ekf.initialised:
            if len(flat) >= 2:
                try:
                    sol = q_method([m.b_sbc for m in flat], [m.r_ref for m in flat], [m.sigma_rad for m in flat])
                except ValueError:
                    return None
                ekf.initialise(sol.q_bi, np.zeros(3))
                self.ekf_tick = x.meas[-1][0]
                self._h_ekf = self.wheel_h.at(self.ekf_tick * TICK_S)
                self.emit(x.t, "EST_INIT", source="+".join(sorted({m.name for m in flat})))
            return None
        self._known_torque = self._known_body_torque(ekf.q_bi, x.orbit.r_eci_m, x.mag, dipole_eff)
        gated = 0
        for sample_tick, ms in x.meas:
            self._propagate_to(sample_tick)
            gated += sum(not r.accepted for r in ekf.update(ms))
            yield
        if not x.meas:
            self._propagate_to(x.tick)
        return gated

    def _known_body_torque(self, q_bi: np.ndarray, r_eci: np.ndarray, mag, dipole_eff: np.ndarray) -> np.ndarray:
        """The external torque the flight knows (N m, body): the coils' m x B over this period, and
        the gravity gradient at the estimate (KNOWN_GG)."""
        torque = quat.cross3(dipole_eff, field_body_t(mag))
        if self._params["KNOWN_GG"]:
            torque = torque + gravity_gradient_torque(q_bi, r_eci, self.inertia)
        return torque

    def _propagate_to(self, tick: int) -> None:
        """The EKF from its time to ``tick``. The wheels' reaction is the change of their measured
        momentum between the two times, so that over any span it sums to the momentum they took
        (the value used at one end is the one the next interval starts from)."""
        dt = (tick - self.ekf_tick) * TICK_S
        if dt <= 0:
            return
        h1 = self.wheel_h.at(tick * TICK_S)
        self.ekf.propagate(dt, self.inertia, 0.5 * (self._h_ekf + h1), self._known_torque - (h1 - self._h_ekf) / dt,
                           self._field_sbc_t(0.5 * (self.ekf_tick + tick) * TICK_S))
        self.ekf_tick, self._h_ekf = tick, h1

    def _field_sbc_t(self, t: float) -> np.ndarray | None:
        """The onboard field model at ``t`` in body axes of the estimate (T), for the EKF's dipole
        states (None when the EKF was built without them: nothing to compute; EKF_DIPOLE_NOISE
        takes effect when the EKF is next built)."""
        if not self.ekf.has_dipole_states:
            return None
        return quat.to_dcm(self.ekf.q_bi) @ self.field.b_eci_nt(t) * 1e-9
