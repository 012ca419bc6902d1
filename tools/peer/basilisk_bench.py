#!/usr/bin/env python3
"""The peer benchmark: Basilisk flying this project's spacecraft, for speed and physics comparison.

Basilisk (AVS Lab, `bsk` on PyPI) is the open simulation framework most small-satellite GNC teams
would compare against. It is NOT a dependency of this project: install it in a virtual environment
of its own and run this file with that interpreter from the repository root (docs/performance.md):

    python3 -m venv .venv-bsk && .venv-bsk/bin/pip install bsk==2.12.1
    .venv-bsk/bin/python tools/peer/basilisk_bench.py --part speed --reps 1 --dts 0.005

What it measures (each part prints a table; ``--json FILE`` keeps every number):

  speed    an inertial hold for one orbit (5677 s): rigid hub with three reaction wheels on the body
           axes at 1000 rpm, point-mass Earth, perfect navigation, MRP feedback (wn 0.05 rad/s,
           zeta 1) through rwMotorTorque, 1 Hz recorders; wheel model Balanced or JitterSimple
           (imbalance forcing), step ``dt`` 5 ms (our bus tick) and 0.1 s. Reported: set-up and
           run wall time, real-time factor (simulated s per wall s), us per step. The figure to put
           beside ours is `adcs bench`'s mission and wheel-loop factors (simulated s per wall s).
  jitter   a free body (no gravity, no control) with one JitterSimple wheel at 418.8 rad/s
           (h_req / Iw, thesis Sec. 3.7): the static case is the Z wheel 0.1 m off the body Z axis
           with Us only, the dynamic case the X wheel at the origin with Ud only; the body rate on
           each axis is fitted to a sinusoid at the wheel speed plus a quadratic trend, and the
           amplitude compared with the thesis' analytic 5.99 and 0.60 arcsec/s (`adcs jitter`
           gives ours, measured the same way on plant/dynamics.py's gyrostat).
  start    a cold start in a fresh interpreter: import numpy, import Basilisk, import the modules
           above, build and initialise the speed scenario (`adcs bench` reports our set-up).

The wheel and imbalance numbers come from the project's own owner of them,
plant/wheel_disturbances.py (numpy only, so Basilisk's environment can import it); the body
inertia is the default mission's (tools/scenarios/mission.toml [spacecraft] inertia_kg_m2). The
orbit is the thesis' 500 km, e = 0.000092, i = 97.4 deg (docs/reference.md), as classical elements
at the ascending node (Basilisk does not propagate a TLE here; for a speed figure the orbit's
phase does not matter).
"""
from __future__ import annotations

import time

_T_START = time.perf_counter()

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

_T_NUMPY = time.perf_counter()

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from plant import wheel_disturbances as wd  # noqa: E402  (numpy only)

try:
    import Basilisk  # noqa: E402,F401
except ImportError:
    sys.exit("basilisk_bench: Basilisk is not installed in this interpreter; expected the peer's own "
             "virtual environment (python3 -m venv .venv-bsk && .venv-bsk/bin/pip install bsk==2.12.1)")
_T_BASILISK = time.perf_counter()
from Basilisk.architecture import messaging  # noqa: E402
from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback, rwMotorTorque  # noqa: E402
from Basilisk.simulation import reactionWheelStateEffector, simpleNav, spacecraft  # noqa: E402
from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion, simIncludeGravBody, simIncludeRW  # noqa: E402

_T_MODULES = time.perf_counter()

MASS_KG = 20.0                                   # thesis: a 20 kg satellite (docs/reference.md)
INERTIA_KGM2 = tuple(tomllib.loads((ROOT / "tools/scenarios/mission.toml").read_text())["spacecraft"]["inertia_kg_m2"])
RATED_MOMENTUM_NMS = 60e-3                       # RW-0.06 rating [assumed] (docs/reference.md)
ORBIT_ALT_M, ORBIT_E, ORBIT_I_DEG = 500e3, 0.000092, 97.4
EARTH_RADIUS_M = 6378.137e3
ONE_ORBIT_S = 5677.0                             # about the thesis orbit's period (5671 s), as the original table
JITTER_SPEED_RAD_S = 418.8                       # h_req / Iw = 36.9 mNms / 88.1e-6 kg m^2 (thesis Eq. 3.7.1)
HOLD_WN_RAD_S, HOLD_ZETA = 0.05, 1.0             # the hold's closed loop (small-angle MRP feedback)
ARCSEC = math.pi / 180.0 / 3600.0
AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
WHEEL_MODELS = {"Balanced": messaging.BalancedWheels, "JitterSimple": messaging.JitterSimple}


def _hub(sc) -> None:
    """Our body: 20 kg, the mission's principal inertia, centre of mass at the body origin."""
    sc.hub.mHub = MASS_KG
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = np.diag(INERTIA_KGM2).tolist()


def _wheels(model, speeds_rpm=(0.0, 0.0, 0.0), positions=((0.0, 0.0, 0.0),) * 3,
            us=(wd.STATIC_IMBALANCE_KGM,) * 3, ud=(wd.DYNAMIC_IMBALANCE_KGM2,) * 3):
    """Three wheels on the body axes with the project's rotor inertia, torque limit and imbalances."""
    factory = simIncludeRW.rwFactory()
    for k in range(3):
        rw = factory.create("custom", list(AXES[k]), Js=wd.ROTOR_INERTIA_KG_M2, u_max=wd.MAX_WHEEL_TORQUE_NM,
                            Omega_max=RATED_MOMENTUM_NMS / wd.ROTOR_INERTIA_KG_M2 / macros.RPM,
                            Omega=float(speeds_rpm[k]), rWB_B=list(positions[k]), RWModel=model,
                            useRWfriction=False, label=f"RW{'XYZ'[k]}")
        rw.U_s, rw.U_d = float(us[k]), float(ud[k])
    return factory, reactionWheelStateEffector.ReactionWheelStateEffector()


def build_hold(dt_s: float, model_name: str, sim_s: float):
    """The speed scenario (module docstring); returns (sim, attitude-error recorder, objects to keep)."""
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("proc").addTask(sim.CreateNewTask("task", macros.sec2nano(dt_s)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "sat"
    _hub(sc)
    sim.AddModelToTask("task", sc, 1)
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    gravity.addBodiesTo(sc)
    factory, wheels = _wheels(WHEEL_MODELS[model_name], speeds_rpm=(1000.0, 1000.0, 1000.0))
    factory.addToSpacecraft("wheels", wheels, sc)
    sim.AddModelToTask("task", wheels, 2)
    nav, guide, err = simpleNav.SimpleNav(), inertial3D.inertial3D(), attTrackingError.attTrackingError()
    ctrl, motor = mrpFeedback.mrpFeedback(), rwMotorTorque.rwMotorTorque()
    for model, tag in ((nav, "nav"), (guide, "guide"), (err, "err"), (ctrl, "ctrl"), (motor, "motor")):
        model.ModelTag = tag
        sim.AddModelToTask("task", model)
    guide.sigma_R0N = [0.0, 0.0, 0.0]
    j = max(INERTIA_KGM2)       # gains for the largest moment: wn = sqrt(K / (4 J)), zeta = P / (2 J wn)
    ctrl.K, ctrl.P, ctrl.Ki = 4.0 * j * HOLD_WN_RAD_S ** 2, 2.0 * HOLD_ZETA * j * HOLD_WN_RAD_S, -1.0
    motor.controlAxes_B = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    vehicle = messaging.VehicleConfigMsgPayload()
    vehicle.ISCPntB_B = np.diag(INERTIA_KGM2).flatten().tolist()
    vehicle_msg = messaging.VehicleConfigMsg().write(vehicle)
    wheel_params = factory.getConfigMessage()
    nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
    err.attNavInMsg.subscribeTo(nav.attOutMsg)
    err.attRefInMsg.subscribeTo(guide.attRefOutMsg)
    ctrl.guidInMsg.subscribeTo(err.attGuidOutMsg)
    ctrl.vehConfigInMsg.subscribeTo(vehicle_msg)
    ctrl.rwParamsInMsg.subscribeTo(wheel_params)
    ctrl.rwSpeedsInMsg.subscribeTo(wheels.rwSpeedOutMsg)
    motor.rwParamsInMsg.subscribeTo(wheel_params)
    motor.vehControlInMsg.subscribeTo(ctrl.cmdTorqueOutMsg)
    wheels.rwMotorCmdInMsg.subscribeTo(motor.rwMotorTorqueOutMsg)
    err_log = err.attGuidOutMsg.recorder(macros.sec2nano(max(1.0, dt_s)))        # 1 Hz, light
    sim.AddModelToTask("task", err_log)
    oe = orbitalMotion.ClassicElements()
    oe.a, oe.e, oe.i = EARTH_RADIUS_M + ORBIT_ALT_M, ORBIT_E, ORBIT_I_DEG * macros.D2R
    oe.Omega = oe.omega = oe.f = 0.0
    sc.hub.r_CN_NInit, sc.hub.v_CN_NInit = orbitalMotion.elem2rv(earth.mu, oe)
    sc.hub.sigma_BNInit = [[0.1], [0.2], [-0.3]]              # about 80 deg from the hold attitude
    sc.hub.omega_BN_BInit = [[0.001], [-0.002], [0.003]]
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(sim_s))
    return sim, err_log, (gravity, factory, vehicle_msg, wheel_params, sc, wheels, nav, guide, err, ctrl, motor)


def speed_run(dt_s: float, model_name: str, sim_s: float) -> dict:
    t0 = time.perf_counter()
    sim, err_log, _keep = build_hold(dt_s, model_name, sim_s)
    t1 = time.perf_counter()
    sim.ExecuteSimulation()
    t2 = time.perf_counter()
    err_deg = 4.0 * np.degrees(np.arctan(np.linalg.norm(np.asarray(err_log.sigma_BR), axis=1)))
    return {"setup_s": t1 - t0, "run_s": t2 - t1, "steps": round(sim_s / dt_s), "final_error_deg": float(err_deg[-1])}


def jitter_run(case: str, dt_s: float, sim_s: float = 2.0) -> dict:
    """One imbalance source alone on a free body (module docstring); amplitudes in arcsec/s."""
    rpm = JITTER_SPEED_RAD_S / macros.RPM
    if case == "static":
        speeds, positions, us, ud, axis = (0, 0, rpm), ((0, 0, 0), (0, 0, 0), (wd.WHEEL_LEVER_ARM_M, 0, 0)), \
            (0, 0, wd.STATIC_IMBALANCE_KGM), (0, 0, 0), 2
    else:
        speeds, positions, us, ud, axis = (rpm, 0, 0), ((0, 0, 0),) * 3, (0, 0, 0), (wd.DYNAMIC_IMBALANCE_KGM2, 0, 0), 0
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("proc").addTask(sim.CreateNewTask("task", macros.sec2nano(dt_s)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "sat"
    _hub(sc)
    sc.hub.r_CN_NInit = sc.hub.v_CN_NInit = [[0.0], [0.0], [0.0]]
    sc.hub.sigma_BNInit = sc.hub.omega_BN_BInit = [[0.0], [0.0], [0.0]]
    sim.AddModelToTask("task", sc, 1)
    factory, wheels = _wheels(messaging.JitterSimple, speeds, positions, us, ud)
    factory.addToSpacecraft("wheels", wheels, sc)
    sim.AddModelToTask("task", wheels, 2)
    state_log = sc.scStateOutMsg.recorder()
    sim.AddModelToTask("task", state_log)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(sim_s))
    t0 = time.perf_counter()
    sim.ExecuteSimulation()
    wall = time.perf_counter() - t0
    t = state_log.times() * macros.NANO2SEC
    w = np.asarray(state_log.omega_BN_B)
    basis = np.column_stack([np.ones_like(t), t, t * t, np.cos(JITTER_SPEED_RAD_S * t), np.sin(JITTER_SPEED_RAD_S * t)])
    coef, *_ = np.linalg.lstsq(basis, w, rcond=None)
    amp = np.hypot(coef[3], coef[4]) / ARCSEC
    return {"case": case, "dt_s": dt_s, "wall_s": wall, "wheel_axis": "XYZ"[axis],
            **{f"amplitude_{a}_arcsec_s": float(amp[k]) for k, a in enumerate("xyz")}}


def analytic_jitter() -> dict:
    """The thesis' Eqs. 3.7.2-3.7.5 with our inertia: static on Z, dynamic on the two transverse axes."""
    w = JITTER_SPEED_RAD_S
    return {"static_z": wd.WHEEL_LEVER_ARM_M * wd.STATIC_IMBALANCE_KGM * w / INERTIA_KGM2[2] / ARCSEC,
            "dynamic_y": wd.DYNAMIC_IMBALANCE_KGM2 * w / INERTIA_KGM2[1] / ARCSEC,
            "dynamic_z": wd.DYNAMIC_IMBALANCE_KGM2 * w / INERTIA_KGM2[2] / ARCSEC}


def start_child() -> None:
    """In a fresh interpreter (``--start-child``): the import and set-up times, as one JSON line."""
    t0 = time.perf_counter()
    build_hold(0.005, "JitterSimple", 1.0)
    print(json.dumps({"numpy_s": _T_NUMPY - _T_START, "basilisk_s": _T_BASILISK - _T_NUMPY,
                      "modules_s": _T_MODULES - _T_BASILISK, "build_s": time.perf_counter() - t0}))


def start_runs(reps: int) -> list[dict]:
    rows = []
    for _ in range(reps):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, __file__, "--start-child"], capture_output=True, text=True,
                           check=True, timeout=600)
        rows.append({**json.loads(p.stdout.strip().splitlines()[-1]), "process_s": time.perf_counter() - t0})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=("all", "speed", "jitter", "start"), default="all")
    ap.add_argument("--reps", type=int, default=3, help="repetitions; the median is reported (default 3)")
    ap.add_argument("--dts", type=float, nargs="+", default=[0.005, 0.1], help="speed steps, s")
    ap.add_argument("--models", nargs="+", choices=list(WHEEL_MODELS), default=list(WHEEL_MODELS))
    ap.add_argument("--orbit-s", type=float, default=ONE_ORBIT_S, help="simulated time of the speed part, s")
    ap.add_argument("--jitter-dts", type=float, nargs="+", default=[0.0005, 0.0001], help="jitter steps, s")
    ap.add_argument("--json", type=Path, default=None, help="write every result to this file")
    ap.add_argument("--start-child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.start_child:
        start_child()
        return 0
    if a.reps < 1 or a.orbit_s <= 0 or min(a.dts + a.jitter_dts) <= 0:
        ap.error("--reps must be >= 1 and every time > 0")
    results: dict = {"basilisk": Basilisk.__path__[0], "python": sys.version.split()[0], "inertia_kgm2": INERTIA_KGM2}
    print(f"Basilisk at {results['basilisk']}, python {results['python']}, inertia {INERTIA_KGM2} kg m^2")
    if a.part in ("all", "start"):
        rows = start_runs(a.reps)
        results["start"] = rows
        print(f"\ncold start, fresh interpreter (median of {a.reps}), s")
        for key in ("numpy_s", "basilisk_s", "modules_s", "build_s", "process_s"):
            print(f"  {key:<12} {statistics.median(r[key] for r in rows):7.3f}")
    if a.part in ("all", "speed"):
        results["speed"] = []
        print(f"\ninertial hold, {a.orbit_s:g} s simulated, median of {a.reps}")
        print(f"  {'wheels':<13}{'dt [s]':>8}{'steps':>9}{'set-up [s]':>11}{'run [s]':>9}{'x real time':>12}"
              f"{'us/step':>9}{'final error [deg]':>19}")
        for dt in a.dts:
            for model in a.models:
                runs = [speed_run(dt, model, a.orbit_s) for _ in range(a.reps)]
                wall = statistics.median(r["run_s"] for r in runs)
                row = {"model": model, "dt_s": dt, "runs": runs, "run_s": wall, "real_time_factor": a.orbit_s / wall}
                results["speed"].append(row)
                print(f"  {model:<13}{dt:>8g}{runs[0]['steps']:>9}{statistics.median(r['setup_s'] for r in runs):>11.2f}"
                      f"{wall:>9.2f}{a.orbit_s / wall:>12.0f}{wall / runs[0]['steps'] * 1e6:>9.2f}"
                      f"{runs[-1]['final_error_deg']:>19.2e}")
    if a.part in ("all", "jitter"):
        expected = analytic_jitter()
        results["jitter"] = {"analytic_arcsec_s": expected, "runs": []}
        print(f"\nimbalance jitter, free body, one wheel at {JITTER_SPEED_RAD_S} rad/s, 2 s, JitterSimple [arcsec/s]")
        print("  analytic: static Z {static_z:.3f}; dynamic Y {dynamic_y:.3f}, Z {dynamic_z:.3f}".format(**expected))
        for case in ("static", "dynamic"):
            for dt in a.jitter_dts:
                r = jitter_run(case, dt)
                results["jitter"]["runs"].append(r)
                print(f"  {case:<8} dt {dt:<7g} fitted x {r['amplitude_x_arcsec_s']:.4f}  y {r['amplitude_y_arcsec_s']:.4f}"
                      f"  z {r['amplitude_z_arcsec_s']:.4f}   (wall {r['wall_s']:.2f} s)")
    if a.json:
        a.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
