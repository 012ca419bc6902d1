"""PNG plots (matplotlib, Agg backend: no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bus.contract import TICK_S  # noqa: E402
from tools.analysis.wheel_analysis import RAD_S_TO_RPM  # noqa: E402


#: One line style per wheel axis where axes may coincide (closed-loop steps of the same size).
AXIS_STYLES = {"X": {"lw": 4.0, "alpha": 0.6}, "Y": {"lw": 1.5}, "Z": {"lw": 1.8, "ls": "--", "zorder": 3}}


def wheel_steps(path: Path, open_loop: list[dict], closed_loop: list[dict],
                speed_rad_s: dict[str, np.ndarray], window_s: float = 60.0) -> None:
    """Speeds sampled every tick (bus/contract.py TICK_S). Left: open-loop duty steps (the thesis'
    Fig. 4.5). Right: closed-loop speed steps as a fraction of each step; steps of the same size on
    different axes coincide there, so each axis has its own line style (X solid and wide, Y solid,
    Z dashed on top) and every one stays visible."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for s in open_loop:
        i0 = int(round(s["start_s"] / TICK_S))
        rpm = speed_rad_s[s["axis"]][i0:i0 + int(window_s / TICK_S)] * RAD_S_TO_RPM
        ax1.plot(np.arange(len(rpm)) * TICK_S, rpm, label=f"D = {s['duty']:g} ({s['axis']}, tau {s['time_constant_s']:.2f} s)")
    ax1.set(xlabel="Time (s)", ylabel="Angular rate (rpm)", title="Open-loop duty steps")
    ax1.grid(True)
    if open_loop:
        ax1.legend(loc="lower right")
    for s in closed_loop:
        i0 = int(round(s["start_s"] / TICK_S))
        rpm = speed_rad_s[s["axis"]][i0:i0 + int(10.0 / TICK_S)] * RAD_S_TO_RPM
        ax2.plot(np.arange(len(rpm)) * TICK_S, (rpm - s["from_rpm"]) / (s["to_rpm"] - s["from_rpm"]),
                 **AXIS_STYLES.get(s["axis"], {}), label=f"{s['from_rpm']:g} -> {s['to_rpm']:g} rpm ({s['axis']}, settles {s['settling_time_s']} s)")
    ax2.set(xlabel="Time from command (s)", ylabel="Fraction of the step", title="Closed-loop speed steps")
    ax2.grid(True)
    if closed_loop:
        ax2.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sensors(path: Path, log, truth: np.ndarray, frames: list[str]) -> None:
    """The thesis' Figs. 4.1-4.3: magnetometer in body frame, coarse and fine sun vectors (dots:
    what crossed the bus; lines: truth), and the star tracker's validity."""
    panels = [f for f in ("MAG_DATA", "CSS_DATA", "FSS_DATA", "STR_STAR1") if f in frames]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 3.0 * len(panels)), sharex=True, squeeze=False)
    colours = ("tab:blue", "tab:orange", "tab:green")
    for ax, name in zip(axes[:, 0], panels):
        t, s = log.array(name)
        if name == "MAG_DATA":
            for i, (k, c) in enumerate(zip(("BX", "BY", "BZ"), colours)):
                ax.plot(t, s[k] / 1000.0, ".", ms=1.5, color=c, label=f"B{k[1].lower()} (bus)")
                ax.plot(truth[:, 0], truth[:, 1 + i] / 1000.0, "-", lw=0.6, color="k")
            ax.set(ylabel="Geomagnetic field (uT)", title="Magnetometer, body frame (Fig. 4.1)")
        elif name in ("CSS_DATA", "FSS_DATA"):
            valid = s["VALID"] > 0
            if name == "CSS_DATA":
                vec = np.column_stack([s["I_PX"] - s["I_MX"], s["I_PY"] - s["I_MY"], s["I_PZ"] - s["I_MZ"]])
                norm = np.linalg.norm(vec, axis=1)
                vec = vec / np.where(norm > 0, norm, 1.0)[:, None]
                title = "Coarse sun sensor, unit sun vector (Fig. 4.2)"
            else:
                vec = np.column_stack([s["SX"], s["SY"], s["SZ"]])
                title = "Fine sun sensor, unit sun vector (Fig. 4.3)"
            for i, c in enumerate(colours):
                ax.plot(t[valid], vec[valid, i], ".", ms=1.5, color=c, label=f"S{'xyz'[i]} (bus)")
                ax.plot(truth[:, 0], truth[:, 4 + i], "-", lw=0.6, color="k")
            ax.set(ylabel="Unit sun vector", title=title, ylim=(-1.2, 1.2))
        else:
            ax.step(t, s["VALID"], where="post", color="tab:purple", label="valid")
            ax.set(ylabel="Star tracker valid", title="Star tracker output (Sun/Earth exclusion)", ylim=(-0.1, 1.1))
        ax.grid(True)
        ax.legend(loc="upper right", markerscale=6, fontsize=8)
    axes[-1, 0].set_xlabel("Time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


MODE_COLOURS = {"SAFE": "tab:red", "NOMINAL": "tab:green", "IMAGING": "tab:blue", "TARGET": "tab:purple"}
# the thesis' imaging figures (docs/reference.md): they apply in the pass windows only
POINTING_REQ_ARCSEC, STABILITY_REQ_ARCSEC_S = 70.0, 7.0
BAND_ALPHA = 0.08                 # mode shading, light enough to read the data through


def _mode_bands(ax, timeline: list[dict]) -> list:
    """Shade the time axis by flight mode, one colour per mode; the legend handles of the modes shown."""
    from matplotlib.patches import Patch
    for seg in timeline:
        ax.axvspan(seg["start_s"], seg["end_s"], color=MODE_COLOURS.get(seg["mode"], "grey"), alpha=BAND_ALPHA, lw=0)
    shown = [m for m in MODE_COLOURS if any(seg["mode"] == m for seg in timeline)]
    return [Patch(color=MODE_COLOURS[m], alpha=3 * BAND_ALPHA, label=f"mode {m}") for m in shown]


def _legend_outside(ax, extra: list = ()) -> None:
    """The legend to the right of the axes, off the data (the figure is saved with bbox 'tight')."""
    handles, labels = ax.get_legend_handles_labels()
    handles, labels = handles + list(extra), labels + [h.get_label() for h in extra]
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)


def _limit_in_windows(ax, limit: float, windows: list[dict], unit: str) -> None:
    """The requirement line across the pass windows only, where it applies."""
    for k, w in enumerate(windows):
        ax.hlines(limit, w["start_s"], w["end_s"], colors="k", linestyles="--", lw=1.2,
                  label=f"{limit:g} {unit} limit (pass windows only)" if k == 0 else None)


def mission(out: Path, rec, timeline: list[dict], windows: list[dict] = ()) -> None:
    """rates.png, attitude_error.png (the whole run, then each pass window: pointing and knowledge
    against 70 arcsec, stability against 7 arcsec/s, limits drawn only where they apply), wheels.png,
    torquers.png, modes.png. Mode shading has a key; legends sit to the right of the data."""
    slow = rec.slow
    if not slow:
        return
    t = np.array([r["t_s"] for r in slow])
    fast_t = np.array([r[0] for r in rec.fast])

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out / name, dpi=110, bbox_inches="tight")
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(11, 4))
    ax.semilogy(fast_t, np.degrees([r[4] for r in rec.fast]), lw=0.7, label="|w_BO| truth")
    est = [r["rate_bo_est_deg_s"] if r["rate_bo_est_deg_s"] is not None else np.nan for r in slow]
    ax.semilogy(t, est, ".", ms=2, label="|w_BO| estimated")
    ax.axhline(0.5, color="k", ls="--", lw=0.8, label="0.5 deg/s (detumbled)")
    bands = _mode_bands(ax, timeline)
    ax.set(xlabel="Time (s)", ylabel="Body rate relative to ORC (deg/s)", title="Rates (shaded by mode)")
    ax.grid(True, which="both")
    _legend_outside(ax, bands)
    save(fig, "rates.png")

    arcsec = 180 / np.pi * 3600
    err = np.array([r[2] for r in rec.fast]) * arcsec
    rate_err = np.array([r[3] for r in rec.fast]) * arcsec
    know = np.array([r["knowledge_err_arcsec"] if r["knowledge_err_arcsec"] is not None else np.nan for r in slow])
    passes = [w for w in windows if w.get("samples")]
    fig, axes = plt.subplots(1 + 2 * len(passes), 1, figsize=(11, 4 + 5 * len(passes)), squeeze=False)
    ax = axes[0, 0]
    ax.semilogy(fast_t, err, lw=0.6, label="pointing error (truth vs target)")
    ax.semilogy(t, know, ".", ms=2, label="knowledge error (EKF vs truth)")
    _limit_in_windows(ax, POINTING_REQ_ARCSEC, passes, "arcsec")
    bands = _mode_bands(ax, timeline)
    ax.set(xlabel="Time (s)", ylabel="arcsec", title="Attitude error, whole run (shaded by mode)")
    ax.grid(True, which="both")
    _legend_outside(ax, bands)
    for k, w in enumerate(passes):
        f = (fast_t >= w["start_s"]) & (fast_t < w["end_s"])
        s_ = (t >= w["start_s"]) & (t < w["end_s"])
        ax = axes[1 + 2 * k, 0]
        ax.plot(fast_t[f], err[f], lw=0.7, label=f"pointing (p95 {w['pointing_error_arcsec_p95']:g})")
        ax.plot(t[s_], know[s_], ".", ms=3, label=f"knowledge (p95 {w['knowledge_error_arcsec_p95']:g})")
        ax.axhline(POINTING_REQ_ARCSEC, color="k", ls="--", lw=0.8, label=f"{POINTING_REQ_ARCSEC:g} arcsec limit")
        ax.set(ylabel="arcsec", title=f"{w['mode']} pass {w['start_s']:g}-{w['end_s']:g} s: pointing and knowledge")
        ax.grid(True)
        _legend_outside(ax)
        ax = axes[2 + 2 * k, 0]
        ax.plot(fast_t[f], rate_err[f], lw=0.7, color="tab:orange",
                label=f"stability |w - w_target| (p95 {w['stability_arcsec_s_p95']:g})")
        ax.axhline(STABILITY_REQ_ARCSEC_S, color="k", ls="--", lw=0.8, label=f"{STABILITY_REQ_ARCSEC_S:g} arcsec/s limit")
        ax.set(xlabel="Time (s)", ylabel="arcsec/s", title=f"{w['mode']} pass: stability")
        ax.grid(True)
        _legend_outside(ax)
    save(fig, "attitude_error.png")

    fig, ax = plt.subplots(figsize=(10, 4))
    wheels = np.array([r["wheel_rpm"] for r in slow])
    for i, a in enumerate("XYZ"):
        ax.plot(t, wheels[:, i], lw=0.8, label=f"wheel {a}")
    ax.set(xlabel="Time (s)", ylabel="Wheel speed (rpm)", title="Wheel speeds")
    ax.grid(True)
    _legend_outside(ax)
    save(fig, "wheels.png")

    fig, ax = plt.subplots(figsize=(10, 4))
    counts = np.array([r["mtq_counts"] for r in slow]) * 10
    for i, a in enumerate("XYZ"):
        ax.step(t, counts[:, i], where="post", lw=0.8, label=f"coil {a}")
    ecl = np.array([r["eclipse"] for r in slow])
    ax.fill_between(t, -800, 800, where=ecl, color="grey", alpha=0.2, label="eclipse")
    ax.set(xlabel="Time (s)", ylabel="On-time (ms per 1 s period)", title="Torquer on-times", ylim=(-850, 850))
    ax.grid(True)
    _legend_outside(ax)
    save(fig, "torquers.png")

    fig, ax = plt.subplots(figsize=(10, 2.5))
    names = list(MODE_COLOURS)
    for seg in timeline:
        y = names.index(seg["mode"])
        ax.plot([seg["start_s"], seg["end_s"]], [y, y], lw=8, solid_capstyle="butt", color=MODE_COLOURS[seg["mode"]])
    ax.set(yticks=range(4), yticklabels=names, xlabel="Time (s)", title="Mode timeline")
    ax.grid(True, axis="x")
    save(fig, "modes.png")
