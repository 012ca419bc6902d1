"""The page: one Bokeh document per browser tab, drawn from a ``TelemetryStore``.

Layout (top to bottom), every plot on ONE shared simulation-time axis (Open MCT's principle: pan or
zoom one, all follow): the header (source, simulation and wall time, mode, link health, latest
values), the mode history as coloured bands, attitude error and the estimator's 1-sigma against the
70 arcsec line (drawn only in the imaging and target passes, where the requirement applies), truth
pointing and knowledge error (run folders only), stability against 7 arcsec/s (run folders only),
wheel speeds and their commands, coil on-times, CAN frames per second and rejects, link packets per
second, and the FDIR events as a list with their times.

Live, a 1 s periodic callback of the tab streams what is new since its cursors, thinned to
``POINTS_PER_UPDATE`` per series (the header shows every latest value exactly), each plot's source
rolling over at ``DISPLAY_POINTS``, so a tab's memory and drawing work are bounded whatever the rate; a closed tab's
session (and its callback) is discarded by the server within seconds, and the feed never waits on a
tab. Replay adds a time slider: the plots show the run up to the slider's time, the header the
values at it.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
import time

from bokeh.layouts import column, row
from bokeh.models import (ColumnDataSource, DataTable, Div, Legend, Range1d, Slider, Span,
                          TableColumn)
from bokeh.plotting import figure

from tools.ground.telemetry_page.store import SERIES, TelemetryStore

UPDATE_MS = 1000
POINTS_PER_UPDATE = 10          # per series and update: a 50 Hz stream is drawn at 10 points a second
DISPLAY_POINTS = 7_200          # per series in the browser: 12 min at 10 points a second
X_STEP_S = 60.0                 # live: the time axis ends at the next whole minute, so it moves once a minute
WIDTH = 1100
MODE_COLOURS = {"SAFE": "#d62728", "NOMINAL": "#2ca02c", "IMAGING": "#1f77b4", "TARGET": "#9467bd"}
AXIS_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
# No dashed lines on streamed data: Chromium's software canvas strokes a long dashed path so slowly
# that the page stops answering (measured: a 5 Hz dashed wheel command hung the tab within a minute).
# error axes: fixed log range, 0.1 arcsec to 1e6 (180 deg is 648,000 arcsec). A log axis left to follow
# data that is all NaN (SAFE has no control error) has no valid range and stalls the browser.
LOG_RANGE_ARCSEC = (0.1, 1.0e6)


def _fmt(v: float, digits: int = 1) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _clock(wall: float) -> str:
    return "-" if math.isnan(wall) else time.strftime("%H:%M:%S", time.gmtime(wall)) + " UTC"


def thin(rows: list, n: int) -> list:
    """At most ``n`` of ``rows``, evenly spaced, the last always kept (the page draws, the header tells)."""
    if len(rows) <= n:
        return rows
    step = len(rows) / n
    return [rows[min(len(rows) - 1, int(round((k + 1) * step)) - 1)] for k in range(n)]


class Page:
    """The models of one tab and how they follow the store."""

    def __init__(self, store: TelemetryStore, replay: bool) -> None:
        self.store, self.replay = store, replay
        self.cursors = {name: 0 for name in SERIES}
        self.sources = {name: ColumnDataSource({c: [] for c in ("t", *cols)}) for name, cols in SERIES.items()}
        self.bands = ColumnDataSource({"left": [], "right": [], "colour": [], "mode": []})
        self.events = ColumnDataSource({"t": [], "severity": [], "text": []})
        self.events_seen = -1
        # one x range for every plot, set by the server once per update: a shared DataRange1d would be
        # recomputed, and every plot repainted, once per streamed source (7 x 7 repaints a second)
        self.x = Range1d(0.0, 1.0)
        self.y_ranges: list[tuple[Range1d, str, tuple[str, ...]]] = []
        self._y_set: dict[int, bool] = {}
        self.cursor_lines: list[Span] = []
        self.values = {key: Div(text="-", name=f"value-{key}", styles={"font-family": "monospace"})
                       for key in ("source", "t-sim", "wall", "mode", "att-error", "sigma", "speed-x", "speed-y",
                                   "speed-z", "coils", "frames", "rejected", "link-rate", "heartbeat-age", "bad")}
        # fixed sizes throughout: a stretching layout re-flows the whole page whenever a live axis's tick
        # labels change width, which starves the browser on a loaded machine
        self.layout = column(self._header(), *self._plots(), self._event_table())

    # ------------------------------------------------------------------ building
    def _header(self):
        v = self.values
        def cell(label: str, key: str):
            return column(Div(text=f"<b>{label}</b>"), v[key], width=150)
        title = Div(text="<h2 style='margin:4px 0'>ADCS telemetry</h2>", name="title")
        return column(title, v["source"],
                      row(cell("sim time (s)", "t-sim"), cell("wall time", "wall"), cell("mode", "mode"),
                          cell("att error (arcsec)", "att-error"), cell("est 1-sigma (arcsec)", "sigma"),
                          cell("link msgs/s", "link-rate"), cell("last heartbeat (s ago)", "heartbeat-age")),
                      row(cell("wheel X (rpm)", "speed-x"), cell("wheel Y (rpm)", "speed-y"),
                          cell("wheel Z (rpm)", "speed-z"), cell("coil on-time X Y Z", "coils"),
                          cell("CAN frames in", "frames"), cell("CAN rejects", "rejected"),
                          cell("bad MAVLink", "bad")))

    def _figure(self, title: str, y_label: str, height: int = 240, log: bool = False,
                series: str | None = None, columns: tuple[str, ...] = ()):
        """A plot on the shared time axis. Its y range is fixed (log plots), or set by the server from
        ``series``' ``columns`` at each update: BokehJS auto-ranging on a live page stalled Chromium."""
        y = Range1d(*LOG_RANGE_ARCSEC) if log else Range1d(0.0, 1.0)
        if series is not None:
            self.y_ranges.append((y, series, columns))
        p = figure(title=title, height=height, width=WIDTH, x_range=self.x, y_range=y,
                   x_axis_label="simulation time (s)", y_axis_label=y_label, min_border_left=80,
                   tools="xpan,xwheel_zoom,box_zoom,reset,save", y_axis_type="log" if log else "linear")
        p.add_layout(Legend(orientation="horizontal", location="top_left", border_line_alpha=0), "above")
        p.legend.click_policy = "hide"
        if self.replay:
            span = Span(location=0.0, dimension="height", line_color="black", line_dash="dotted")
            p.add_layout(span)
            self.cursor_lines.append(span)
        return p

    def _plots(self):
        s = self.sources
        modes = self._figure("ADCS mode", "", height=140)
        modes.quad(left="left", right="right", bottom=0, top=1, fill_color="colour", line_color=None,
                   legend_field="mode", source=self.bands)
        modes.yaxis.visible = False
        err = self._figure("Attitude error (flight estimate) against the passes' limit", "arcsec", log=True)
        err.line("t", "att_error_arcsec", source=s["att_error"], legend_label="attitude error", color="#1f77b4")
        err.line("t", "sigma_arcsec", source=s["att_error"], legend_label="estimator 1-sigma", color="#7f7f7f")
        err.line("t", "limit_arcsec", source=s["att_error"], legend_label="70 arcsec (passes)", color="red")
        plots = [modes, err]
        if self.replay:
            truth = self._figure("Truth: pointing and knowledge error (run folder)", "arcsec", log=True)
            truth.line("t", "pointing_arcsec", source=s["knowledge"], legend_label="pointing error", color="#d62728")
            truth.line("t", "knowledge_arcsec", source=s["knowledge"], legend_label="knowledge error",
                       color="#9467bd")
            stab = self._figure("Truth: stability in the passes", "arcsec/s", series="stability",
                                columns=("stability_arcsec_s", "limit_arcsec_s"))
            stab.scatter("t", "stability_arcsec_s", source=s["stability"], legend_label="|w - w_target|", size=2)
            stab.line("t", "limit_arcsec_s", source=s["stability"], legend_label="7 arcsec/s", color="red")
            plots += [truth, stab]
        wheels = self._figure("Wheel speeds (solid) and commands (wide, pale)", "rpm", series="wheels",
                              columns=SERIES["wheels"])
        for axis, colour in zip("xyz", AXIS_COLOURS):
            wheels.line("t", f"speed_{axis}", source=s["wheels"], legend_label=f"{axis.upper()}", color=colour)
            wheels.line("t", f"cmd_{axis}", source=s["wheels"], legend_label=f"{axis.upper()} cmd", color=colour,
                        line_width=5, line_alpha=0.25)
        coils = self._figure("Coil on-times (counts of 10 ms per 1 s period)", "counts", series="coils",
                             columns=SERIES["coils"])
        for axis, colour in zip("xyz", AXIS_COLOURS):
            coils.step("t", f"on_{axis}", source=s["coils"], legend_label=axis.upper(), color=colour, mode="after")
        plots += [wheels, coils]
        if not self.replay:
            bus = self._figure("CAN bus (flight host)", "frames/s, count", series="bus", columns=SERIES["bus"])
            bus.line("t", "frames_per_s", source=s["bus"], legend_label="frames in per s", color="#1f77b4")
            bus.line("t", "rejected", source=s["bus"], legend_label="rejected (total)", color="#d62728")
            link = self._figure("Ground link", "packets per wall s", height=180, series="link",
                                columns=SERIES["link"])
            link.line("t", "msgs_per_s", source=s["link"], legend_label="MAVLink packets/s", color="#2ca02c")
            plots += [bus, link]
        if self.replay:
            t0, t1 = self._time_span()
            self.slider = Slider(start=t0, end=max(t1, t0 + 1.0), value=max(t1, t0 + 1.0), step=1.0,
                                 title="simulation time (s)", name="time-slider", width=WIDTH)
            self.slider.on_change("value_throttled", lambda _a, _o, new: self.show_until(new))
            plots.insert(0, self.slider)
        return plots

    def _event_table(self):
        cols = [TableColumn(field="t", title="sim time (s)", width=90), TableColumn(field="severity",
                title="severity", width=90), TableColumn(field="text", title="event", width=800)]
        return column(Div(text="<b>FDIR and other events</b>"),
                      DataTable(source=self.events, columns=cols, height=200, width=WIDTH, name="events",
                                index_position=None))

    def _time_span(self) -> tuple[float, float]:
        ts = [r[0] for s in self.store.series.values() if s.rows for r in (s.rows[0], s.rows[-1])]
        return (min(ts), max(ts)) if ts else (0.0, 1.0)

    # ------------------------------------------------------------------ updating
    def _show_values(self, now) -> None:
        v, store = self.values, self.store
        v["source"].text = store.source
        v["t-sim"].text = _fmt(now.t_sim, 2)
        v["wall"].text = _clock(now.wall) if not self.replay else "(replay)"
        v["mode"].text = now.mode
        v["att-error"].text = _fmt(now.att_error_arcsec, 1)
        v["sigma"].text = _fmt(now.sigma_arcsec, 1)
        for axis, speed in zip("xyz", now.speed_rpm):
            v[f"speed-{axis}"].text = _fmt(speed, 1)
        v["coils"].text = " ".join(str(c) for c in now.on_time)
        v["frames"].text = str(now.frames_in)
        v["rejected"].text = str(now.rejected)
        v["bad"].text = str(now.bad)
        v["link-rate"].text = _fmt(store.messages_per_s(now.wall), 1) if not self.replay else "-"
        v["heartbeat-age"].text = _fmt(store.heartbeat_age_s(), 1) if not self.replay else "-"

    def _bands(self, until: float = math.inf) -> dict:
        rows = [(a, min(b, until), m) for a, b, m in self.store.modes if a <= until]
        return {"left": [r[0] for r in rows], "right": [r[1] for r in rows],
                "colour": [MODE_COLOURS.get(r[2], "#bbbbbb") for r in rows], "mode": [r[2] for r in rows]}

    def _event_rows(self, until: float = math.inf) -> dict:
        ev = [e for e in self.store.events if not (e[0] > until)]
        return {"t": [round(e[0], 2) for e in ev], "severity": [e[1] for e in ev], "text": [e[2] for e in ev]}

    def update(self) -> None:
        """Live: stream what is new since this tab's cursors."""
        store = self.store
        with store.lock:
            new = {}
            for name, series in store.series.items():
                rows, self.cursors[name] = series.since(self.cursors[name])
                if rows:
                    new[name] = rows
            bands = self._bands()
            events = self._event_rows() if store.events_count != self.events_seen else None
            self.events_seen = store.events_count
            self._show_values(store.now)
        for name, rows in new.items():
            cols = ("t", *SERIES[name])
            rows = thin(rows, POINTS_PER_UPDATE)
            self.sources[name].stream({c: [r[i] for r in rows] for i, c in enumerate(cols)},
                                      rollover=DISPLAY_POINTS)
        if bands["left"] != list(self.bands.data["left"]) or bands["right"] != list(self.bands.data["right"]):
            self.bands.data = bands
        self._follow()
        if events is not None:
            self.events.data = events

    def _follow(self) -> None:
        """The shared time axis from the oldest sample held to the next whole ``X_STEP_S`` after now, and
        each linear plot's y range grown (never shrunk, 20 % headroom) to what it holds: a range moves
        rarely, since every move repaints every plot sharing it."""
        t0, t1 = self._time_span()
        end = (math.floor(t1 / X_STEP_S) + 1) * X_STEP_S
        if t1 > t0 and (self.x.start, self.x.end) != (t0, end):
            if self.replay or end != self.x.end or self.x.start > t0:
                self.x.update(start=t0, end=t1 if self.replay else end)
        for y, name, columns in self.y_ranges:
            data = self.sources[name].data
            values = [v for c in columns for v in data[c] if v is not None and math.isfinite(v)]
            if not values:
                continue
            lo, hi = min(values), max(values)
            if self.replay or not self._y_set.get(id(y)):
                y.update(start=lo - (0.05 * (hi - lo) or 1.0), end=hi + (0.05 * (hi - lo) or 1.0))
                self._y_set[id(y)] = True
            elif lo < y.start or hi > y.end:
                pad = 0.2 * (max(hi, y.end) - min(lo, y.start)) or 1.0
                y.update(start=min(lo, y.start) - pad, end=max(hi, y.end) + pad)

    def show_until(self, t: float) -> None:
        """Replay: the run up to simulation time ``t``; the header the values at it."""
        store = self.store
        now = dataclasses.replace(store.now)        # this tab's values: other tabs keep theirs
        for name, series in store.series.items():
            rows = list(series.rows)
            k = bisect.bisect_right([r[0] for r in rows], t)
            cols = ("t", *SERIES[name])
            self.sources[name].data = {c: [r[i] for r in rows[:k]] for i, c in enumerate(cols)}
            if name == "att_error" and k:
                now.att_error_arcsec, now.sigma_arcsec = rows[k - 1][1], rows[k - 1][2]
            if name == "wheels" and k:
                now.speed_rpm = rows[k - 1][1:4]
            if name == "coils" and k:
                now.on_time = tuple(int(c) if not math.isnan(c) else 0 for c in rows[k - 1][1:4])
        now.t_sim = t
        band = [m for a, _b, m in store.modes if a <= t]
        now.mode = band[-1] if band else "-"
        self.bands.data = self._bands(t)
        self.events.data = self._event_rows(t)
        self._follow()
        for span in self.cursor_lines:
            span.location = t
        self._show_values(now)


def make_document(store: TelemetryStore, replay: bool):
    """The Bokeh application function: builds one tab's page and, live, its periodic update."""
    def build(doc) -> None:
        page = Page(store, replay)
        doc.title = "ADCS telemetry"
        doc.add_root(page.layout)
        if replay:
            page.show_until(page.slider.value)
        else:
            page.update()
            doc.add_periodic_callback(page.update, UPDATE_MS)
    return build
