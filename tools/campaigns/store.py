"""The campaign's results on disk, streamed as runs complete.

    campaign.json     what the campaign is (scenario, seed, dispersions): a resume must match it
    runs.csv          the journal: one row per finished run, flushed and fsync'ed as it arrives, so a
                      killed campaign loses only the runs in flight; a torn last line is dropped on resume
    summaries.jsonl   each run's whole summary (mode timeline, events), one JSON line per run
    runs.parquet      the same table as runs.csv, typed (pyarrow), written when the campaign ends
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

FIXED = ["run", "seed", "status", "error", "wall_s", "final_mode"]
TEXT = {"status", "error", "final_mode"}


class Journal:
    """runs.csv (and summaries.jsonl) of one campaign folder."""

    def __init__(self, out: Path, columns: list[str], identity: str, resume: bool) -> None:
        self.out = Path(out)
        self.columns = columns
        self.path = self.out / "runs.csv"
        self.summaries = self.out / "summaries.jsonl"
        ident_path = self.out / "campaign.json"
        self.done: dict[int, dict[str, str]] = {}
        if self.path.exists() or ident_path.exists():
            if not resume:
                raise ValueError(f"--out {self.out}: holds a campaign already (runs.csv); add --resume to "
                                 "continue it, or choose another --out")
            if not ident_path.exists() or json.loads(ident_path.read_text() or "null") != json.loads(identity):
                raise ValueError(f"--resume: {self.out} holds a different campaign (scenario, seed, duration, "
                                 "dispersions or calibration differ from campaign.json); expected the same campaign file")
            self.done = self._recover()
        else:
            ident_path.write_text(json.dumps(json.loads(identity), indent=2) + "\n")
            self._rewrite([])
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._file, fieldnames=self.columns)

    def _recover(self) -> dict[int, dict[str, str]]:
        """The complete rows of runs.csv (a torn last line dropped); the file rewritten with just those."""
        text = self.path.read_text(encoding="utf-8") if self.path.exists() else ""
        if text and not text.endswith("\n"):
            text = text[: text.rfind("\n") + 1]
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is not None and header != self.columns:
            raise ValueError(f"--resume: {self.path} has other columns than this campaign's; expected the same "
                             "campaign file")
        rows: dict[int, dict[str, str]] = {}
        for fields in reader:
            if len(fields) == len(self.columns) and fields[0].isdigit():
                rows[int(fields[0])] = dict(zip(self.columns, fields))
        self._rewrite(sorted(rows.values(), key=lambda r: int(r["run"])))
        return rows

    def _rewrite(self, rows: list[dict[str, str]]) -> None:
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=self.columns)
            w.writeheader()
            w.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def append(self, row: dict[str, Any], summary: dict | None) -> None:
        """One finished run: its summary line, then its row (the row is what counts as done)."""
        if summary is not None:
            with open(self.summaries, "a", encoding="utf-8") as f:
                f.write(json.dumps({"run": row["run"], "seed": row["seed"], **summary}, default=str) + "\n")
        text = {c: _text(row.get(c)) for c in self.columns}
        self._writer.writerow(text)
        self._file.flush()
        os.fsync(self._file.fileno())
        self.done[int(row["run"])] = text

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def rows(self, runs: int | None = None) -> list[dict[str, str]]:
        """Done rows in run order (the first ``runs`` runs if given)."""
        return [self.done[k] for k in sorted(self.done) if runs is None or k < runs]


def _text(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def number(text: str) -> float | None:
    """A table cell as a number (None: empty or not a number)."""
    try:
        x = float(text)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def write_parquet(path: Path, columns: list[str], rows: list[dict[str, str]]) -> None:
    """runs.parquet: numeric columns as float64 (run and seed int64), text as strings, empty = null."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    arrays = {}
    for c in columns:
        cells = [r.get(c, "") for r in rows]
        if c in ("run", "seed"):
            arrays[c] = pa.array([int(x) for x in cells], type=pa.int64())
        elif c in TEXT or any(x != "" and number(x) is None and x not in ("nan", "inf") for x in cells):
            arrays[c] = pa.array([x if x != "" else None for x in cells], type=pa.string())
        else:
            arrays[c] = pa.array([number(x) for x in cells], type=pa.float64())
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(pa.table(arrays), tmp)
    os.replace(tmp, path)
