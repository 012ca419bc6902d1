"""The plant-kind run behind `adcs sim --scenario sensors`: every sensor frame decoded from the bus
into CSV, truth beside it, error statistics in the summary, and the thesis-style figures."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from bus import buslog
from bus.contract import TICK_S
from bus.receiver import total_rejects
from tools.analysis import plots
from tools.composition.plant_system import SENSOR_FRAMES, PlantSystem
from tools.scenario import Scenario

TRUTH_EVERY_S = 0.1


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    return np.degrees(np.arccos(np.clip((a * b).sum(axis=1) / (na * nb), -1.0, 1.0)))


def run(scn: Scenario, out: Path, interface: str | None, channel: str | None, progress,
        realtime: bool = False, speed: float = 1.0,
        busy_wait: bool = False, bus_log: str = "gz") -> dict:
    frames = [f for s, names in SENSOR_FRAMES.items() if s in scn.sections and scn[s]["enabled"] for f in names]
    system = PlantSystem(scn, interface, channel, log_path=buslog.log_path(out, bus_log), frame_log=frames)
    every = round(TRUTH_EVERY_S / TICK_S)
    truth_rows: list[list[float]] = []

    def on_tick(tick: int) -> None:
        if tick % every == 0:
            t = system.truth
            ws = t.world
            b = t.dcm_bi @ np.asarray(ws.b_eci_nt)
            s = t.dcm_bi @ np.asarray(ws.sun_eci)
            truth_rows.append([t.t_s, *b, *s, ws.sunlit_fraction, *np.degrees(system.spacecraft.rate_orc_sbc())])

    system.run(on_tick=on_tick, progress=progress, realtime=realtime, speed=speed, busy_wait=busy_wait)
    truth = np.array(truth_rows)
    with open(out / "truth.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "b_sbc_x_nt", "b_sbc_y_nt", "b_sbc_z_nt", "sun_sbc_x", "sun_sbc_y", "sun_sbc_z",
                    "sunlit_fraction", "rate_orc_x_deg_s", "rate_orc_y_deg_s", "rate_orc_z_deg_s"])
        w.writerows([[f"{v:.6g}" for v in row] for row in truth])
    log = system.frame_log
    for name in frames:
        log.write_csv(out / f"{name.lower()}.csv", name)
    stats: dict[str, dict] = {}

    def truth_at(t: np.ndarray, cols: slice) -> np.ndarray:
        idx = np.clip(np.rint(t / TRUTH_EVERY_S).astype(int), 0, len(truth) - 1)
        return truth[idx, cols]

    if "MAG_DATA" in frames:
        t, s = log.array("MAG_DATA")
        err = np.column_stack([s["BX"], s["BY"], s["BZ"]]) - truth_at(t, slice(1, 4))
        stats["magnetometer"] = {"samples": len(t), "error_sigma_nt": np.round(err.std(axis=0), 1).tolist(),
                                 "error_mean_nt": np.round(err.mean(axis=0), 1).tolist()}
    for name, key in (("CSS_DATA", "css"), ("FSS_DATA", "fss")):
        if name not in frames:
            continue
        t, s = log.array(name)
        valid = s["VALID"] > 0
        if key == "css":
            vec = np.column_stack([s["I_PX"] - s["I_MX"], s["I_PY"] - s["I_MY"], s["I_PZ"] - s["I_MZ"]])
        else:
            vec = np.column_stack([s["SX"], s["SY"], s["SZ"]])
        err = _angle_deg(vec[valid], truth_at(t[valid], slice(4, 7))) if valid.any() else np.array([])
        stats[key] = {"samples": len(t), "valid_fraction": round(float(valid.mean()), 4) if len(t) else 0.0,
                      "error_deg_p50": round(float(np.percentile(err, 50)), 3) if len(err) else None,
                      "error_deg_max": round(float(err.max()), 3) if len(err) else None}
    if "STR_STAR1" in frames:
        t, s = log.array("STR_STAR1")
        stats["star_tracker"] = {"samples": len(t), "valid_fraction": round(float((s["VALID"] > 0).mean()), 4)}
    plots.sensors(out / "sensors.png", log, truth, frames)
    sim_s = scn.n_ticks * TICK_S
    return {"scenario": scn.name, "seed": scn["scenario"]["seed"], "simulated_s": sim_s,
            "sensors": stats, "bus_load_pct": round(system.recorder.load.load_pct(sim_s), 3),
            "frames": system.recorder.frames, "frames_rejected": total_rejects(system.rejects()),
            "real_time_factor": round(sim_s / system.wall_s, 1), "wall_s": system.wall_s,
            **({"realtime": system.realtime} if realtime else {})}

