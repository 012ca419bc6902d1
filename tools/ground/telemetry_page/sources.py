"""What fills the page's store: the live MAVLink link, a recorded .tlog, or a run folder.

- ``LiveFeed``: a thread that owns a ``GroundLink`` (the same receiver as `adcs tlm record`, signed
  where a key is given) and feeds every decoded message into the store; STATUSTEXTs, reassembled by
  the link, become the event list. It stops on ``stop()`` within one poll period (0.2 s).
- ``load_tlog``: the messages of a tlog in their recorded order, as if received.
- ``load_run``: a run folder (`adcs sim --out DIR`): ``telemetry.csv`` (1 Hz rows with the truth's
  pointing and knowledge errors), ``truth.csv`` (the passes' true and target rates, so stability
  |w_BI - A_BT w_TI| in arcsec/s, the definition of `tools/composition/mission_run.py`) and the events
  of ``summary.json``. Truth figures exist only here: a ground station never has them live.
"""
from __future__ import annotations

import csv
import json
import math
import threading
import time
from pathlib import Path

from tools.ground.station import GroundLink, TlogWriter, read_tlog
from tools.ground.telemetry_page.store import (ARCSEC_PER_DEG, PASS_MODES, POINTING_LIMIT_ARCSEC,
                                               STABILITY_LIMIT_ARCSEC_S, TelemetryStore, positive)

POLL_S = 0.2
MAX_RUN_FILE_BYTES = 512 << 20      # a run folder's telemetry.csv / truth.csv read at most this big
ARCSEC_PER_RAD = math.degrees(1.0) * ARCSEC_PER_DEG


class LiveFeed(threading.Thread):
    """Receives the flight's telemetry on ``link`` and writes it into ``store`` until stopped."""

    def __init__(self, store: TelemetryStore, link: str, key: bytes | None = None,
                 tlog: Path | None = None) -> None:
        super().__init__(name="telemetry-page-feed", daemon=True)
        self.store = store
        self.link = GroundLink(link, key)          # raises ValueError on a bad or busy endpoint
        self.tlog = TlogWriter(tlog) if tlog is not None else None
        if self.tlog is not None:
            self.link.hooks.append(self.tlog)      # what the page shows, recorded as `adcs tlm record` does
        self._halt = threading.Event()

    def run(self) -> None:
        g, store = self.link, self.store
        try:
            while not self._halt.is_set():
                for m in g.poll(POLL_S):
                    with store.lock:
                        store.ingest(m, time.time())
                    if self._halt.is_set():
                        break
                with store.lock:
                    store.now.bad = g.bad
                    for _wall, sev, text in g.texts:
                        store.add_event(store.now.t_sim, sev, text)
                    g.texts.clear()                     # bounded: the link keeps appending
        finally:
            g.close()
            if self.tlog is not None:
                self.tlog.close()

    def stop(self) -> None:
        self._halt.set()


def load_tlog(store: TelemetryStore, path: Path) -> None:
    """Replay a .tlog into ``store`` (STATUSTEXTs of one chunk each become events)."""
    for wall, m in read_tlog(path):
        store.ingest(m, wall)
        if m.get_type() == "STATUSTEXT":
            raw = m.text if isinstance(m.text, bytes) else str(m.text).encode()
            store.add_event(store.now.t_sim, str(m.severity), raw.decode("utf-8", "replace").rstrip("\x00"))
    store.source = f"tlog {path}"


def _rows(path: Path) -> list[dict]:
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file; expected a run folder written by `adcs sim --out`") from None
    if size > MAX_RUN_FILE_BYTES:
        raise ValueError(f"{path}: {size} bytes, more than the {MAX_RUN_FILE_BYTES} a replay reads")
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _num(row: dict, key: str) -> float:
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        return math.nan


def _vector(text: str, n: int = 3) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in json.loads(text))
    except (TypeError, ValueError):
        values = ()
    return values if len(values) == n else (math.nan,) * n


def load_run(store: TelemetryStore, folder: Path) -> None:
    """Replay a run folder into ``store`` (see the module docstring for what each file gives)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a folder; expected a run folder written by `adcs sim --out`")
    s = store.series
    for r in _rows(folder / "telemetry.csv"):
        t = _num(r, "t_s")
        if math.isnan(t):
            raise ValueError(f"{folder / 'telemetry.csv'}: a row without a number in t_s")
        mode = r.get("mode", "-") or "-"
        store.now.t_sim = t
        store.set_mode(t, mode)
        err, sigma = _num(r, "control_err_arcsec"), _num(r, "sigma_att_deg") * ARCSEC_PER_DEG
        s["att_error"].append(t, positive(err), positive(sigma),
                              POINTING_LIMIT_ARCSEC if mode in PASS_MODES else math.nan)
        s["knowledge"].append(t, positive(_num(r, "knowledge_err_arcsec")), positive(_num(r, "pointing_err_arcsec")))
        speed = _vector(r.get("wheel_rpm", ""))
        s["wheels"].append(t, *speed, math.nan, math.nan, math.nan)
        coils = _vector(r.get("mtq_counts", ""))
        s["coils"].append(t, *coils)
        store.now.att_error_arcsec, store.now.sigma_arcsec, store.now.speed_rpm = err, sigma, speed
    truth = folder / "truth.csv"
    if truth.exists():
        for r in _rows(truth):
            w = [_num(r, f"w_true_{a}") - _num(r, f"w_target_{a}") for a in "xyz"]
            s["stability"].append(_num(r, "t_s"), math.sqrt(sum(x * x for x in w)) * ARCSEC_PER_RAD,
                                  STABILITY_LIMIT_ARCSEC_S)
    summary = folder / "summary.json"
    if summary.exists():
        try:
            events = json.loads(summary.read_text()).get("events", [])
        except (OSError, ValueError, AttributeError):
            events = []
        for e in events if isinstance(events, list) else []:
            if isinstance(e, dict):
                store.add_event(_num(e, "t_s"), str(e.get("severity", "")),
                                f"{e.get('name', '')}: {e.get('text', '')}")
    store.source = f"run folder {folder}"
