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
from typing import NamedTuple, get_type_hints

import numpy as np


class LogRow(NamedTuple):
    """One row of log.csv, one field per column, in column order (SI units; headings rad; flags 0/1).

    A row is one tick: time_s and the true state it starts from (what the
    sensors read), the estimate and the commands computed in it. The fields
    come in four groups, in this order: the tick, floats, integers, text.
    Floats must be Python floats and integers Python ints (the writer formats
    them with ``repr`` and ``str``).
    """

    tick: int
    # floats
    time_s: float
    x_m: float
    y_m: float
    theta_rad: float
    phi_rad: float
    v_mps: float
    a_mps2: float
    energy_J: float
    power_W: float
    est_x_m: float
    est_y_m: float
    est_theta_rad: float
    cov_xx: float
    cov_yy: float
    cov_tt: float
    speed_cap_mps: float
    v_cmd_mps: float
    steer_rate_cmd_radps: float
    mu: float
    gps_x_m: float
    gps_y_m: float
    vehicle_ahead_distance_m: float
    # integers (flags 0/1, counts, zone and code)
    done: int
    gps_fix: int
    red_light: int
    stop_sign: int
    person: int
    crosswalk: int
    speed_limit: int
    inherent_collision: int
    proximity_collision: int
    gps_lost: int
    energy_empty: int
    kidnap_detected: int
    collisions: int
    contact_ticks: int
    front_zone: int
    front_code: int
    n_vehicles: int
    n_persons: int
    vehicle_ahead: int
    # text
    reason: str
    front_light: str
    event: str


_KIND = get_type_hints(LogRow)
#: Columns of log.csv, in order: the fields of :class:`LogRow`.
COLUMNS: tuple[str, ...] = LogRow._fields
#: the event flags among the columns (0/1 per tick), in the order the plots and the animation show them
FLAG_COLUMNS = ("red_light", "stop_sign", "person", "crosswalk", "speed_limit", "inherent_collision",
                "proximity_collision", "gps_lost", "kidnap_detected")
FLOAT_COLUMNS: tuple[str, ...] = tuple(n for n in COLUMNS if _KIND[n] is float)
INT_COLUMNS: tuple[str, ...] = tuple(n for n in COLUMNS[1:] if _KIND[n] is int)
TEXT_COLUMNS: tuple[str, ...] = tuple(n for n in COLUMNS if _KIND[n] is str)
if COLUMNS != ("tick",) + FLOAT_COLUMNS + INT_COLUMNS + TEXT_COLUMNS:  # the writer's slices rely on the grouping
    raise TypeError("LogRow: fields must be the tick, then floats, then integers, then text")
_FLOATS = slice(1, 1 + len(FLOAT_COLUMNS))
_INTS = slice(_FLOATS.stop, _FLOATS.stop + len(INT_COLUMNS))
_TEXTS = slice(_INTS.stop, None)


def _text(v: str) -> str:
    return v.replace(",", ";").replace("\n", " ").replace('"', "'")


class RunLog:
    """Append-only CSV log. Use as a context manager or call ``close()``; closing flushes."""

    def __init__(self, path: str | Path, flush_every: int = 50, parquet: bool = True) -> None:
        self.path = Path(path)
        #: write log.parquet (the same rows) next to the CSV on close
        self.parquet = parquet
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.flush_every = max(1, int(flush_every))
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(COLUMNS) + "\n")
        self._file.flush()
        self._buffer: list[str] = []
        self.rows = 0

    def append(self, row: LogRow) -> None:
        """Add one tick's row (floats by repr: exact; C-level joins: this runs every tick)."""
        self._buffer.append(f"{row[0]},{','.join(map(repr, row[_FLOATS]))},{','.join(map(str, row[_INTS]))},"
                            f"{','.join(map(_text, row[_TEXTS]))}")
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
                self.write_parquet()

    def write_parquet(self) -> None:
        """log.parquet from the closed CSV (when the log was made with ``parquet``)."""
        if self.parquet:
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
