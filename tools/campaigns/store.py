"""The campaign's results on disk, streamed as runs complete.

    campaign.json     what the campaign is (scenario, seed, dispersions): a resume must match it
    runs.csv          the journal: one row per finished run, flushed and fsync'ed as it arrives, so a
                      killed campaign loses only the runs in flight; a torn last line is dropped on resume
    summaries.jsonl   each run's whole summary (mode timeline, events), one JSON line per run
    runs.parquet      the same table as runs.csv, typed (pyarrow), written when the campaign ends

A folder is a campaign's when it holds campaign.json; any other non-empty folder is refused (its
report.md or summaries.jsonl are someone else's). On resume every row is checked: a row with the wrong
number of fields, a run outside the campaign or another seed than run k's is garbled, a run with two
rows that disagree is doubtful; both are dropped (so re-run) and ``dropped`` says which and why.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Callable

FIXED = ["run", "seed", "status", "error", "wall_s", "final_mode"]
TEXT = {"status", "error", "final_mode"}
MAX_RUNS_CSV_BYTES = 256 * 2**20          # a 10,000-run table is ~30 MB; a bigger runs.csv is not ours


class Journal:
    """runs.csv (and summaries.jsonl) of one campaign folder."""

    def __init__(self, out: Path, columns: list[str], identity: str, resume: bool,
                 seed_of: Callable[[int], int] | None = None) -> None:
        """``seed_of(k)``: run k's seed, to tell a garbled row on resume (None: not checked)."""
        self.out = Path(out)
        self.columns = columns
        self.path = self.out / "runs.csv"
        self.summaries = self.out / "summaries.jsonl"
        ident_path = self.out / "campaign.json"
        self.done: dict[int, dict[str, str]] = {}
        self.dropped: list[str] = []
        if self.path.exists() or ident_path.exists():
            if not resume:
                raise ValueError(f"--out {self.out}: holds a campaign already (runs.csv); add --resume to "
                                 "continue it, or choose another --out")
            if not ident_path.exists() or _identity(ident_path) != json.loads(identity):
                raise ValueError(f"--resume: {self.out} holds a different campaign (scenario, seed, duration, "
                                 "dispersions or calibration differ from campaign.json); expected the same campaign file")
            self.done = self._recover(seed_of)
        else:
            check_folder(self.out)
            ident_path.write_text(json.dumps(json.loads(identity), indent=2) + "\n")
            self._rewrite([])
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._file, fieldnames=self.columns)

    def _recover(self, seed_of: Callable[[int], int] | None) -> dict[int, dict[str, str]]:
        """The sound rows of runs.csv (a torn last line dropped, garbled and disagreeing rows dropped and
        named in ``dropped``); the file rewritten with just those."""
        if self.path.exists() and self.path.stat().st_size > MAX_RUNS_CSV_BYTES:
            raise ValueError(f"--resume: {self.path}: {self.path.stat().st_size} bytes, more than a campaign's "
                             f"table can have ({MAX_RUNS_CSV_BYTES} bytes); expected the runs.csv adcs montecarlo wrote")
        text = self.path.read_text(encoding="utf-8", errors="replace") if self.path.exists() else ""
        if text and not text.endswith("\n"):
            text = text[: text.rfind("\n") + 1]
            self.dropped.append("the torn last line (a run in flight when the campaign stopped)")
        reader = csv.reader(io.StringIO(text))
        rows: dict[int, list[dict[str, str]]] = {}
        garbled: list[int] = []
        try:
            header = next(reader, None)
            if header is not None and header != self.columns:
                raise ValueError(f"--resume: {self.path} has other columns than this campaign's; expected the same "
                                 "campaign file")
            for fields in reader:
                k = int(fields[0]) if fields and fields[0].isascii() and fields[0].isdigit() and len(fields[0]) <= 6 else None
                if (len(fields) != len(self.columns) or k is None
                        or (seed_of is not None and fields[1] != str(seed_of(k)))):
                    garbled.append(reader.line_num)
                    continue
                rows.setdefault(k, []).append(dict(zip(self.columns, fields)))
        except csv.Error as exc:
            raise ValueError(f"--resume: {self.path} line {reader.line_num}: {exc} (csv's limit is "
                             f"{csv.field_size_limit()} characters a field); expected the runs.csv adcs montecarlo "
                             "wrote") from None
        if garbled:
            self.dropped.append(f"{len(garbled)} garbled row(s) (wrong fields, run or seed) at line(s) "
                                f"{', '.join(map(str, garbled[:10]))}{' ...' if len(garbled) > 10 else ''}: re-run")
        done: dict[int, dict[str, str]] = {}
        for k, versions in sorted(rows.items()):
            kinds = {tuple(v for c, v in r.items() if c != "wall_s") for r in versions}
            if len(kinds) == 1:
                done[k] = versions[0]
                if len(versions) > 1:
                    self.dropped.append(f"run {k}: {len(versions) - 1} duplicate row(s) of the same result")
            else:
                self.dropped.append(f"run {k}: {len(versions)} rows that disagree: all dropped, re-run")
        self._rewrite(list(done.values()))
        return done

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


def check_folder(out: Path) -> None:
    """ValueError unless ``out`` is new, empty (but for the output lock) or a campaign's (campaign.json)."""
    out = Path(out)
    if not out.is_dir() or (out / "campaign.json").exists():
        return
    there = sorted(p.name for p in out.iterdir() if p.name != ".adcs.lock")
    if there:
        raise ValueError(f"--out {out}: not empty and not a campaign's folder (no campaign.json; it has "
                         f"{', '.join(there[:4])}{' ...' if len(there) > 4 else ''}); expected a new or empty "
                         "folder, or a campaign's with --resume")


def _identity(path: Path) -> Any:
    """campaign.json's content (None when it is not JSON: then it is no campaign of ours)."""
    try:
        return json.loads(path.read_text(encoding="utf-8") or "null")
    except (ValueError, UnicodeDecodeError):
        return None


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
