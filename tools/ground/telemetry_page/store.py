"""The page's telemetry store: bounded time series fed by MAVLink messages or a run folder.

Every series is a ring of at most ``capacity`` samples (``collections.deque(maxlen=...)``), so the
store's memory is bounded whatever the stream rate or the run's length: with the default capacity
of 30,000 samples a series holds 10 minutes of a 50 Hz stream. A reader (one browser session) keeps
a cursor per series (the count of samples ever appended) and takes only what is new since it.

Time axis: simulation time in seconds (``time_boot_ms / 1000`` of the ADCS messages; HEARTBEAT and
STATUSTEXT, which carry no time, take the latest simulation time received). Wall time of the last
packet is kept beside it, so the page shows both.
"""
from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field

ARCSEC_PER_DEG = 3600.0
DEFAULT_CAPACITY = 30_000          # samples per series: 10 min at 50 Hz
MAX_EVENTS = 500                   # FDIR events and other STATUSTEXTs kept for the list
POINTING_LIMIT_ARCSEC = 70.0       # the imaging and target passes' pointing requirement (docs/reference.md)
STABILITY_LIMIT_ARCSEC_S = 7.0     # the passes' stability requirement (docs/reference.md)
PASS_MODES = ("IMAGING", "TARGET")

# series name -> the columns of one sample after its time
SERIES: dict[str, tuple[str, ...]] = {
    "att_error": ("att_error_arcsec", "sigma_arcsec", "limit_arcsec"),
    "knowledge": ("knowledge_arcsec", "pointing_arcsec"),
    "stability": ("stability_arcsec_s", "limit_arcsec_s"),
    "wheels": ("speed_x", "speed_y", "speed_z", "cmd_x", "cmd_y", "cmd_z"),
    "coils": ("on_x", "on_y", "on_z"),
    "bus": ("frames_per_s", "rejected"),
    "link": ("msgs_per_s",),
}


def positive(v: float) -> float:
    """``v`` where a log axis can draw it, else NaN (a zero error is "none yet", as in SAFE)."""
    return v if v > 0.0 else math.nan


class Series:
    """A bounded ring of (t, values...) samples with a running count for readers' cursors."""

    __slots__ = ("columns", "rows", "count")

    def __init__(self, columns: tuple[str, ...], capacity: int) -> None:
        self.columns = columns
        self.rows: deque[tuple[float, ...]] = deque(maxlen=capacity)
        self.count = 0

    def append(self, t: float, *values: float) -> None:
        self.rows.append((t, *values))
        self.count += 1

    def since(self, cursor: int) -> tuple[list[tuple[float, ...]], int]:
        """The samples appended after ``cursor`` (at most what the ring still holds), and the new cursor."""
        new = min(self.count - cursor, len(self.rows))
        return (list(self.rows)[len(self.rows) - new:] if new > 0 else []), self.count


@dataclass
class Snapshot:
    """The latest values, for the page's header and for tests."""
    t_sim: float = math.nan
    wall: float = math.nan
    mode: str = "-"
    att_error_arcsec: float = math.nan
    sigma_arcsec: float = math.nan
    speed_rpm: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    on_time: tuple[int, int, int] = (0, 0, 0)
    frames_in: int = 0
    rejected: int = 0
    last_heartbeat_wall: float = math.nan
    messages: int = 0
    bad: int = 0


@dataclass
class TelemetryStore:
    """Everything the page draws; written by one feeder thread, read by the page's sessions."""
    capacity: int = DEFAULT_CAPACITY
    mode_names: dict[int, str] = field(default_factory=dict)
    source: str = ""
    series: dict[str, Series] = field(init=False)
    modes: list[tuple[float, float, str]] = field(init=False)       # (start, end, name) bands
    events: deque = field(init=False)
    now: Snapshot = field(init=False)

    def __post_init__(self) -> None:
        if not 1 <= self.capacity <= 10_000_000:
            raise ValueError(f"capacity {self.capacity}: expected 1..10,000,000 samples per series")
        self.series = {name: Series(cols, self.capacity) for name, cols in SERIES.items()}
        self.modes = []
        self.events = deque(maxlen=MAX_EVENTS)
        self.now = Snapshot()
        self.lock = threading.Lock()
        self._bus_prev: tuple[float, int] | None = None
        self._rate_window: deque[float] = deque(maxlen=4096)
        self.events_count = 0

    # ------------------------------------------------------------------ writers
    def set_mode(self, t: float, name: str) -> None:
        """Extend the current mode band to ``t``, or open a new one; at most ``capacity`` bands."""
        if self.modes and self.modes[-1][2] == name:
            start, _, _ = self.modes[-1]
            self.modes[-1] = (start, max(t, start), name)
        else:
            if self.modes:
                start, _, prev = self.modes[-1]
                self.modes[-1] = (start, max(t, start), prev)
            self.modes.append((t, t, name))
            del self.modes[:-self.capacity]
        self.now.mode = name

    def add_event(self, t: float, severity: str, text: str) -> None:
        self.events.append((t, severity, text))
        self.events_count += 1

    def in_pass(self) -> bool:
        return self.now.mode in PASS_MODES

    def ingest(self, msg, wall: float) -> None:
        """One decoded MAVLink message (pymavlink object) received at ``wall`` (s since 1970)."""
        kind = msg.get_type()
        now = self.now
        now.messages += 1
        now.wall = wall
        self._rate_window.append(wall)
        t = getattr(msg, "time_boot_ms", None)
        if t is not None:
            now.t_sim = t / 1000.0
        ts = now.t_sim
        if math.isnan(ts):
            return                         # nothing has a simulation time yet: a HEARTBEAT before data
        if kind == "HEARTBEAT":
            now.last_heartbeat_wall = wall
            self.set_mode(ts, self.mode_names.get(msg.custom_mode, f"MODE {msg.custom_mode}"))
            self.series["link"].append(ts, self.messages_per_s(wall))
        elif kind == "ADCS_ESTIMATOR":
            err = msg.att_error_deg * ARCSEC_PER_DEG
            sigma = msg.sigma_att_deg * ARCSEC_PER_DEG
            now.att_error_arcsec, now.sigma_arcsec = err, sigma
            self.series["att_error"].append(ts, positive(err), positive(sigma),
                                            POINTING_LIMIT_ARCSEC if self.in_pass() else math.nan)
        elif kind == "ADCS_WHEELS":
            s, c = tuple(msg.speed_rpm), tuple(msg.cmd_rpm)
            now.speed_rpm = s
            self.series["wheels"].append(ts, *s, *c)
        elif kind == "ADCS_TORQUERS":
            now.on_time = tuple(int(v) for v in msg.on_time)
            self.series["coils"].append(ts, *now.on_time)
        elif kind == "ADCS_BUS":
            now.frames_in, now.rejected = msg.frames_in, msg.frames_rejected
            rate = math.nan
            if self._bus_prev is not None and ts > self._bus_prev[0]:
                rate = (msg.frames_in - self._bus_prev[1]) / (ts - self._bus_prev[0])
            self._bus_prev = (ts, msg.frames_in)
            self.series["bus"].append(ts, rate, msg.frames_rejected)
        elif kind == "STATUSTEXT":
            pass                               # assembled by the ground link (GroundLink.texts)

    def messages_per_s(self, wall: float, window_s: float = 5.0) -> float:
        """Packets received per wall second over the last ``window_s``."""
        w = self._rate_window
        while w and w[0] < wall - window_s:
            w.popleft()
        return len(w) / window_s

    # ------------------------------------------------------------------ readers
    def heartbeat_age_s(self, wall: float | None = None) -> float:
        hb = self.now.last_heartbeat_wall
        return math.nan if math.isnan(hb) else (time.time() if wall is None else wall) - hb
