"""Parquet outputs: pyarrow pinned to libsumo's Arrow (imports beside it, no warning), log.parquet = log.csv."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from cosim.report.parquet import column_type, write_rows_parquet
from cosim.report.runlog import FLOAT_COLUMNS, INT_COLUMNS, LogRow, RunLog, read_log

ROOT = Path(__file__).resolve().parent.parent
BESIDE_LIBSUMO = r"""
import pyarrow, pyarrow.parquet
import libsumo
libsumo.start(["sumo", "-n", "sumo_nets/track/track.net.xml", "--no-step-log", "true"])
for _ in range(20):
    libsumo.simulationStep()
print("stepped", libsumo.simulation.getTime(), libsumo.simulation.getParameter("", "buildConfig.ARROW_SO_VERSION"))
libsumo.close()
"""


def test_pyarrow_is_the_arrow_release_libsumo_is_built_against():
    r = subprocess.run([sys.executable, "-c", BESIDE_LIBSUMO], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Warning! pyarrow" not in r.stdout + r.stderr
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("stepped")]
    _, t, arrow_so = line.split()
    assert float(t) == 20.0
    major, minor = metadata.version("pyarrow").split(".")[:2]
    assert arrow_so == f"{int(major)}{int(minor):02d}"  # what libsumo compares, e.g. 2300 for pyarrow 23.0


def test_closing_the_log_writes_the_same_rows_as_parquet(tmp_path):
    rng = np.random.default_rng(3)
    with RunLog(tmp_path / "log.csv", flush_every=7) as log:
        for k in range(30):
            log.append(LogRow(k, *(float(v) for v in rng.normal(size=len(FLOAT_COLUMNS)) * 1e3),
                              *(int(v) for v in rng.integers(0, 3, size=len(INT_COLUMNS))),
                              "cruise" if k % 2 else "red_light", "r", ""))
    csv_log = read_log(tmp_path / "log.csv")
    table = pq.read_table(tmp_path / "log.parquet")
    assert table.column_names == list(csv_log)
    assert table.schema.field("tick").type == "int64" and table.schema.field("collisions").type == "int64"
    assert table.schema.field("x_m").type == "double" and table.schema.field("reason").type == "string"
    for name in FLOAT_COLUMNS:
        assert [v.hex() for v in table.column(name).to_pylist()] == [v.hex() for v in csv_log[name]]
    assert table.column("tick").to_pylist() == list(range(30))
    assert table.column("reason").to_pylist()[:2] == ["red_light", "cruise"]


def test_rows_are_typed_by_their_values(tmp_path):
    assert column_type([1, None, 3]) == "int64"
    assert column_type([1, 2.5]) == "float64"
    assert column_type([True, False, None]) == "bool"
    assert column_type(["a", 1]) == "string"
    assert column_type([None]) == "string"
    rows = [{"a": 1, "b": 0.5, "c": True, "d": "x"}, {"a": 2, "b": None, "c": False, "d": None}]
    t = pq.read_table(write_rows_parquet(rows, ["a", "b", "c", "d"], tmp_path / "t.parquet"))
    assert t.to_pylist() == rows
