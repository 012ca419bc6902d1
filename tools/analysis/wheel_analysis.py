"""Step-response figures of the wheel-step scenario, from the plant's true wheel speeds.

Open loop (a duty command from rest): ``time_constant_s`` is the time from the command to 63.2 %
of the rise to the steady speed, the steady speed being the mean over the last
``steady_window_s`` of the step. Closed loop (a speed command following a speed command):
``rise_time_s`` 10 % to 90 % of the step, ``overshoot_pct`` of the step size,
``settling_time_s`` until the speed last leaves +-``settle_band_rpm`` of the target,
``steady_error_rpm`` the mean error over the last ``steady_window_s``.
Times are measured from the command's timeline time (so they include the bus and command latency).
"""
from __future__ import annotations

import math

import numpy as np

from bus.contract import TICK_S

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)


def _windows(timeline: list[dict], end_s: float):
    """(entry, previous entry of that axis or None, window end) for each timeline entry."""
    by_axis: dict[str, list[dict]] = {}
    for e in sorted(timeline, key=lambda e: e["t_s"]):
        by_axis.setdefault(e["axis"], []).append(e)
    for entries in by_axis.values():
        for i, e in enumerate(entries):
            if e["t_s"] >= end_s:                   # a run cut short (--duration) ends the timeline
                break
            prev = entries[i - 1] if i else None
            stop = min(entries[i + 1]["t_s"] if i + 1 < len(entries) else end_s, end_s)
            yield e, prev, stop


def analyse(timeline: list[dict], speed_rad_s: dict[str, np.ndarray],
            steady_window_s: float, settle_band_rpm: float) -> tuple[list[dict], list[dict]]:
    end_s = len(next(iter(speed_rad_s.values()))) * TICK_S
    open_loop, closed_loop = [], []
    for e, prev, stop in _windows(timeline, end_s):
        i0, i1 = int(round(e["t_s"] / TICK_S)), int(round(stop / TICK_S))
        rpm = speed_rad_s[e["axis"]][i0:i1] * RAD_S_TO_RPM
        t = np.arange(len(rpm)) * TICK_S
        n_steady = max(1, int(steady_window_s / TICK_S))
        steady = float(rpm[-n_steady:].mean())
        if e["mode"] == "duty":
            start = float(rpm[0])
            crossed = np.nonzero((rpm - start) >= 0.632 * (steady - start))[0]
            open_loop.append({"axis": e["axis"], "duty": e["value"], "start_s": e["t_s"],
                              "time_constant_s": float(t[crossed[0]]) if len(crossed) else None,
                              "steady_speed_rpm": round(steady, 2)})
        elif e["mode"] == "speed" and prev is not None and prev["mode"] == "speed":
            r0, r1 = prev["value"], e["value"]
            step = r1 - r0
            frac = (rpm - r0) / step
            i10, i90 = np.argmax(frac >= 0.1), np.argmax(frac >= 0.9)
            outside = np.nonzero(np.abs(rpm - r1) > settle_band_rpm)[0]
            closed_loop.append({
                "axis": e["axis"], "from_rpm": r0, "to_rpm": r1, "start_s": e["t_s"],
                "rise_time_s": round(float(t[i90] - t[i10]), 3) if frac.max() >= 0.9 else None,
                "overshoot_pct": round(max(0.0, float(frac.max() - 1.0) * 100.0), 3),
                "settling_time_s": round(float(t[outside[-1] + 1]) if len(outside) else 0.0, 3)
                if not len(outside) or outside[-1] + 1 < len(t) else None,
                "steady_error_rpm": round(steady - r1, 4),
                "peak_to_peak_last_window_rpm": round(float(np.ptp(rpm[-n_steady:])), 3)})
    return open_loop, closed_loop
