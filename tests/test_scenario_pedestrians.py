"""The shipped campus_gps_pedestrians scenario: its two scripted pedestrians really cross in front of
the car, which stops for each (no contact) and goes on to the goal."""

from __future__ import annotations

import numpy as np

from cosim import paths
from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import load_scenario


def test_the_car_stops_for_each_scripted_pedestrian(tmp_path):
    sc = load_scenario(paths.SCENARIOS_DIR / "campus_gps_pedestrians.toml")
    res = run_scenario(sc, paths.SCENARIOS_DIR, RunOptions(progress=False, plots=False, animation=False,
                                                           out=tmp_path / "run", transport="inprocess"))
    assert res.reached_goal and res.summary["collisions"] == 0
    log = read_log(tmp_path / "run" / "log.csv")
    person = np.asarray(log["person"], float) > 0
    t = np.asarray(log["time_s"], float)
    v = np.asarray(log["v_mps"], float)
    y = np.asarray(log["y_m"], float)
    starts = np.flatnonzero(person & ~np.r_[False, person[:-1]])
    ends = np.flatnonzero(person & ~np.r_[person[1:], False])
    assert len(starts) == 2, list(zip(t[starts], t[ends]))
    for (i, j), crosswalk_y in zip(zip(starts, ends), (140.0, 160.0)):
        assert v[i:j + 1].min() < 0.05                     # a full stop while the person is ahead
        assert crosswalk_y - 6.0 < y[j] < crosswalk_y      # before that crosswalk (rear axle)
        assert v[j + 1:j + 40].max() > 1.0                 # and on again once the lane is clear
