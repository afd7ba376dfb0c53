"""A sweep's results: one row per run (axis values, status, every scalar summary key), as CSV, Parquet, JSON.

sweep.csv is rewritten whole each time a run ends (a few kB: a reader never
sees half a row, and the columns grow when a later run has more keys);
sweep.parquet holds the same table, sweep.json the spec, the versions and the
status of every run.
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path
from typing import Any

#: written into a run's folder when the sweep's task ends: what a rerun reads to skip it
RECORD_FILE = "sweep_run.json"
#: summary keys that are not figures of the run (kept out of the table: long, or per tick)
SKIPPED_SUMMARY_KEYS = ("replans", "events", "warnings", "versions", "transport_detail", "report_problems")
#: the columns every row starts with
LEAD_COLUMNS = ("index", "name", "scenario", "seed")
STATUS_COLUMNS = ("status", "run_id", "error", "attempts", "run_dir")


def flatten_scalars(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> {"a.b": scalar}; lists and the SKIPPED_SUMMARY_KEYS are left out."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if not prefix and k in SKIPPED_SUMMARY_KEYS:
            continue
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten_scalars(v, prefix=f"{name}."))
        elif v is None or isinstance(v, (bool, int, float, str)):
            out[name] = v
    return out


def run_row(point, record: dict[str, Any]) -> dict[str, Any]:
    """The table row of a run: who it is (index, scenario, seed, axis values), its status, its summary."""
    row: dict[str, Any] = {"index": point.index, "name": point.name, "scenario": point.scenario,
                           "seed": point.seed}
    row.update(point.axis_values)
    row.update({"status": record.get("status"), "run_id": record.get("run_id"), "error": record.get("error"),
                "attempts": record.get("attempts", 1), "run_dir": record.get("run_dir")})
    summary = record.get("summary") or {}
    for k, v in flatten_scalars(summary).items():
        if k not in row:
            row[k] = v
    return row


def columns_of(rows: list[dict[str, Any]], axes: list[str]) -> list[str]:
    cols = list(LEAD_COLUMNS) + [a for a in axes] + list(STATUS_COLUMNS)
    seen = set(cols)
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    return cols


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return v


def write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    def write(f):
        w = csv.writer(f)
        w.writerow(columns)
        for r in sorted(rows, key=lambda r: r["index"]):
            w.writerow([_cell(r.get(c)) for c in columns])
    _atomic_write(Path(path), write)


def write_json(path: Path, data: dict[str, Any]) -> None:
    _atomic_write(Path(path), lambda f: f.write(json.dumps(data, indent=1, default=str, allow_nan=True)))


def write_parquet(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    from cosim.report.parquet import write_rows_parquet

    def as_cell(v):
        return json.dumps(v) if isinstance(v, (list, dict)) else v

    ordered = [{c: as_cell(r.get(c)) for c in columns} for r in sorted(rows, key=lambda r: r["index"])]
    write_rows_parquet(ordered, columns, path)
