"""cosim compare: key figures side by side, time per control reason, paths and speeds overlaid."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.master import RunOptions, run_scenario
from cosim.report.compare import (KEY_FIGURES, compare_command, compare_table, distance_along, format_table,
                                  load_runs, reason_times, run_folders)
from cosim.scenario import load_scenario, scenario_folder


def test_reason_times_and_distance_are_counted_from_the_log():
    log = {"reason": np.array(["cruise", "cruise", "red_light", "cruise", "goal"], dtype=object),
           "x_m": np.array([0.0, 3.0, 3.0, 3.0, 6.0]), "y_m": np.array([0.0, 4.0, 4.0, 4.0, 8.0]),
           "event": np.array(["", "", "kidnap", "", ""], dtype=object)}
    assert reason_times(log, 0.1) == pytest.approx({"cruise": 0.3, "goal": 0.1, "red_light": 0.1})
    assert list(reason_times(log, 0.1)) == ["cruise", "goal", "red_light"]  # longest first
    assert distance_along(log).tolist() == [0.0, 5.0, 5.0, 5.0, 10.0]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    base = load_scenario("track_basic")
    out = []
    for seed, vph in ((1, 0.0), (2, 0.0)):
        sc = dataclasses.replace(base, simulation=dataclasses.replace(base.simulation, seed=seed),
                                 controller=dataclasses.replace(base.controller, stp=0.05))
        d = tmp_path_factory.mktemp(f"run{seed}")
        run_scenario(sc, scenario_folder("track_basic"),
                     RunOptions(transport="inprocess", out=d, progress=False, plots=False, animation=False,
                                max_ticks=200))
        out.append(d)
    return out


def test_compare_two_runs(two_runs, tmp_path, capsys):
    runs = load_runs(run_folders(two_runs))
    header, rows = compare_table(runs)
    assert header[:len(KEY_FIGURES) + 1] == ["run"] + [h for _, h in KEY_FIGURES]
    assert [r[0] for r in rows] == [d.name for d in two_runs]
    i_dist = header.index("distance m")
    assert all(r[i_dist] == run.summary["distance_driven_m"] > 5 for r, run in zip(rows, runs))
    reason_cols = [j for j, h in enumerate(header) if h.endswith(" s") and h not in dict(KEY_FIGURES).values()]
    assert reason_cols, header
    for r in rows:  # the reasons' times add up to the simulated time
        assert sum(r[j] for j in reason_cols) == pytest.approx(200 * 0.1)
    text = format_table(header, rows)
    assert "#1" in text and "#2" in text and "tracking rms m" in text
    compare_command(two_runs, tmp_path / "cmp")
    printed = capsys.readouterr().out
    assert "distance m" in printed and str(two_runs[0].name) in printed
    table = list(csv.reader(open(tmp_path / "cmp" / "compare.csv")))
    assert table[0] == header and len(table) == 3
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 20_000


def test_a_folder_that_is_not_a_run_is_named(tmp_path):
    with pytest.raises(CosimError, match="not a run folder"):
        run_folders([tmp_path])
