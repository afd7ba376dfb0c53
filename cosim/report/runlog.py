"""The run's time-series log: CSV written as the run goes, and log.parquet beside it when it closes.

CSV as the run goes: it is readable after a crash up to the last flush.
Floats are written with ``repr`` (shortest exact round trip), so the log is
lossless and the same run gives the same bytes in every transport. Rows are
buffered and flushed every ``flush_every`` ticks and on close. Closing also
writes the same rows as log.parquet (report/parquet.py; pyarrow is pinned to
the Arrow release libsumo is built against, so both live in one process);
the master skips it for a run that failed, whose exit should not wait.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Sequence

import numpy as np

#: Columns of log.csv, in order (SI units; headings rad; flags 0/1): the tick, then floats, integers, text.
#: A row is one tick: time_s and the true state it starts from (what the sensors read), the estimate and
#: the commands computed in it.
FLOAT_COLUMNS: tuple[str, ...] = (
    "time_s",
    "x_m", "y_m", "theta_rad", "phi_rad", "v_mps", "a_mps2", "energy_J", "power_W",
    "est_x_m", "est_y_m", "est_theta_rad", "cov_xx", "cov_yy", "cov_tt", "speed_cap_mps",
    "v_cmd_mps", "steer_rate_cmd_radps", "mu", "gps_x_m", "gps_y_m", "vehicle_ahead_distance_m",
)
INT_COLUMNS: tuple[str, ...] = (
    "done", "gps_fix", "red_light", "stop_sign", "person", "crosswalk", "speed_limit", "inherent_collision",
    "proximity_collision", "gps_lost", "energy_empty", "kidnap_detected",
    "collisions", "contact_ticks", "front_zone", "front_code", "n_vehicles", "n_persons", "vehicle_ahead",
)
TEXT_COLUMNS: tuple[str, ...] = ("reason", "front_light", "event")
COLUMNS: tuple[str, ...] = ("tick",) + FLOAT_COLUMNS + INT_COLUMNS + TEXT_COLUMNS


def _text(v: str) -> str:
    return v.replace(",", ";").replace("\n", " ").replace('"', "'")


def _cell(v) -> str:
    """One value as CSV text: floats by repr (exact), bools as 0/1, text without separators."""
    t = type(v)
    if t is float or t is int:
        return repr(v)
    if t is bool or t is np.bool_:
        return "1" if v else "0"
    if t is str:
        return _text(v)
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (int, np.integer)):
        return repr(int(v))
    return _cell(str(v))


class RunLog:
    """Append-only CSV log. Use as a context manager or call ``close()``; closing flushes."""

    def __init__(self, path: str | Path, columns: Sequence[str] = COLUMNS, flush_every: int = 50,
                 parquet: bool = True) -> None:
        self.path = Path(path)
        #: write log.parquet (the same rows) next to the CSV on close
        self.parquet = parquet
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        self.flush_every = max(1, int(flush_every))
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(self.columns) + "\n")
        self._file.flush()
        self._buffer: list[str] = []
        self.rows = 0

    def append_row(self, tick: int, floats: Sequence[float], ints: Sequence[int], texts: Sequence[str]) -> None:
        """The fast path for rows in :data:`COLUMNS` order (floats by repr, C-level joins)."""
        self._buffer.append(f"{tick},{','.join(map(repr, floats))},{','.join(map(str, ints))},"
                            f"{','.join(map(_text, texts))}")
        self.rows += 1
        if len(self._buffer) >= self.flush_every:
            self.flush()

    def append(self, values: Sequence) -> None:
        if len(values) != len(self.columns):
            raise ValueError(f"log row has {len(values)} values for {len(self.columns)} columns")
        self._buffer.append(",".join([_cell(v) for v in values]))
        self.rows += 1
        if len(self._buffer) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        if self._file.closed:
            return
        if self._buffer:
            self._file.write("\n".join(self._buffer) + "\n")
            self._buffer.clear()
        self._file.flush()

    def close(self, parquet: bool | None = None) -> None:
        """Flush and close; then write log.parquet unless ``parquet`` (default: the constructor's) is false."""
        if not self._file.closed:
            self.flush()
            self._file.close()
            if self.parquet if parquet is None else parquet:
                from cosim.report.parquet import write_log_parquet
                write_log_parquet(self.path)

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """log.csv -> column name -> array (floats where the column is numeric, else strings)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty log (no header)")
    header, body = rows[0], rows[1:]
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = [r[j] if j < len(r) else "" for r in body]
        try:
            out[name] = np.array([float(c) for c in col], dtype=float)
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out
