"""What an ADCS review looks for in the plots: named modes, limits only where they apply, legends off
the data, every wheel axis visible."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bus.contract import TICK_S  # noqa: E402
from tools.analysis import plots  # noqa: E402
from tools.commands import plot_cmd  # noqa: E402


def test_custom_mode_is_drawn_with_the_mode_names():
    assert plot_cmd.field_enum("HEARTBEAT.custom_mode") == {0: "SAFE", 1: "NOMINAL", 2: "IMAGING", 3: "TARGET"}
    assert plot_cmd.field_enum("HEARTBEAT.base_mode") is None          # a bitmask stays numeric
    assert plot_cmd.field_enum("ADCS_WHEELS.speed_rpm[0]") is None
    fig, ax = plt.subplots()
    plot_cmd._enum_panel(ax, "HEARTBEAT.custom_mode", ([0.0, 10.0, 20.0], [0.0, 1.0, 1.0]),
                         plot_cmd.field_enum("HEARTBEAT.custom_mode"))
    assert [t.get_text() for t in ax.get_yticklabels()] == ["SAFE", "NOMINAL", "IMAGING", "TARGET"]
    assert list(ax.get_yticks()) == [0, 1, 2, 3]
    plt.close(fig)


def test_the_pointing_limit_spans_the_pass_windows_only():
    fig, ax = plt.subplots()
    plots._limit_in_windows(ax, 70.0, [{"start_s": 6400.0, "end_s": 6460.0}, {"start_s": 7310.0, "end_s": 7370.0}],
                            "arcsec")
    segments = [seg[:, 0].tolist() for c in ax.collections for seg in c.get_segments()]
    heights = {float(y) for c in ax.collections for seg in c.get_segments() for y in seg[:, 1]}
    assert segments == [[6400.0, 6460.0], [7310.0, 7370.0]] and heights == {70.0}
    plt.close(fig)


def test_mode_shading_has_a_key_and_the_legend_sits_outside_the_axes():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="data")
    bands = plots._mode_bands(ax, [{"mode": "SAFE", "start_s": 0, "end_s": 5}, {"mode": "NOMINAL", "start_s": 5, "end_s": 9}])
    plots._legend_outside(ax, bands)
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["data", "mode SAFE", "mode NOMINAL"]
    fig.canvas.draw()
    box = legend.get_window_extent().transformed(ax.transAxes.inverted())
    assert box.x0 > 1.0                                   # right of the data area
    plt.close(fig)


def test_coinciding_closed_loop_steps_stay_distinguishable(tmp_path):
    t = np.arange(0, 20, TICK_S)
    step = 1000.0 + 100.0 * (1 - np.exp(-np.clip(t - 1.0, 0, None)))
    speeds = {a: step * (2 * np.pi / 60) for a in "XYZ"}
    closed = [{"axis": a, "start_s": 1.0, "from_rpm": 1000.0, "to_rpm": 1100.0, "settling_time_s": 4.0} for a in "XZ"]
    plots.wheel_steps(tmp_path / "w.png", [], closed, speeds)
    styles = {a: (s.get("lw"), s.get("ls", "-")) for a, s in plots.AXIS_STYLES.items()}
    assert len(set(styles.values())) == 3                 # X, Y, Z each drawn their own way
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
