"""Parquet copies of a run's tables: log.parquet beside log.csv, a sweep's table beside its CSV.

pyarrow is pinned to the Arrow release libsumo is built against (pyproject.toml),
so it imports in the same process as libsumo and SUMO steps without libsumo's
incompatibility warning. log.csv stays the log written as the run goes (readable
after a crash); log.parquet is written from it once the run has ended, with the
columns typed (tick and flags as integers, text as strings, floats exact).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from cosim.errors import missing_package
from cosim.report.runlog import FLOAT_COLUMNS, INT_COLUMNS, read_log


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise missing_package("pyarrow", "writing Parquet (log.parquet, sweep.parquet)") from None
    return pa, pq


def write_log_parquet(csv_path: str | Path) -> Path:
    """A run's log.csv -> log.parquet next to it (the same rows and values, typed columns)."""
    pa, pq = _pyarrow()
    csv_path = Path(csv_path)
    log = read_log(csv_path)
    ints = set(INT_COLUMNS) | {"tick"}
    floats = set(FLOAT_COLUMNS)
    arrays, names = [], []
    for name, values in log.items():
        if name in ints:
            arrays.append(pa.array(values.astype("int64"), type=pa.int64()))
        elif name in floats:
            arrays.append(pa.array(values.astype("float64"), type=pa.float64()))
        else:
            arrays.append(pa.array([str(v) for v in values], type=pa.string()))
        names.append(name)
    path = csv_path.with_suffix(".parquet")
    pq.write_table(pa.Table.from_arrays(arrays, names=names), path)
    return path


def column_type(values: Sequence[Any]) -> str:
    """The Parquet type of a column of Python values: bool, int64, float64 or string (None = missing)."""
    present = [v for v in values if v is not None]
    if not present:
        return "string"
    if all(isinstance(v, bool) for v in present):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return "int64"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return "float64"
    return "string"


def write_rows_parquet(rows: Sequence[dict[str, Any]], columns: Sequence[str], path: str | Path) -> Path:
    """Rows (dicts) -> a Parquet file with the given columns, each typed by :func:`column_type`."""
    pa, pq = _pyarrow()
    arrays = []
    for name in columns:
        values = [r.get(name) for r in rows]
        kind = column_type(values)
        if kind == "bool":
            arrays.append(pa.array(values, type=pa.bool_()))
        elif kind == "int64":
            arrays.append(pa.array(values, type=pa.int64()))
        elif kind == "float64":
            arrays.append(pa.array([None if v is None else float(v) for v in values], type=pa.float64()))
        else:
            arrays.append(pa.array([None if v is None else _text(v) for v in values], type=pa.string()))
    path = Path(path)
    pq.write_table(pa.Table.from_arrays(arrays, names=list(columns)), path)
    return path


def _text(v: Any) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    return str(v)
