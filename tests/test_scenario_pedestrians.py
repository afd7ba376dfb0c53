"""The shipped campus_gps_pedestrians scenario: its two scripted pedestrians really cross in front of
the car, which stops for each (no contact) and goes on to the goal.

The first crosses the car's lane before the central junction: the car stops before it (the camera's
person in the corridor). The second crosses on the crosswalk beyond the junction, which the car's way
through the junction passes over: the car yields to it at the junction's stop line (SUMO's right of
way: a person on a crossing of the ego's way) until it is over, then drives through."""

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
    t = np.asarray(log["time_s"], float)
    v = np.asarray(log["v_mps"], float)
    y = np.asarray(log["y_m"], float)
    reason = np.asarray(log["reason"])
    stands_for_person = (v < 0.05) & np.isin(reason, ["person", "crossing_person"])
    starts = np.flatnonzero(stands_for_person & ~np.r_[False, stands_for_person[:-1]])
    ends = np.flatnonzero(stands_for_person & ~np.r_[stands_for_person[1:], False])
    assert len(starts) == 2, list(zip(t[starts], t[ends]))
    (i1, j1), (i2, j2) = zip(starts, ends)
    assert set(reason[i1:j1 + 1]) == {"person"} and 140.0 - 6.0 < y[j1] < 140.0   # before the first crosswalk
    assert set(reason[i2:j2 + 1]) == {"crossing_person"}
    assert y[j2] < 160.0 - 15.0                           # at the junction's line, not on the junction
    walk2 = (29.3, 29.3 + 10.0)                           # the second pedestrian on its crosswalk
    assert t[i2] < walk2[1] and t[j2] > walk2[0] + 5.0
    for j in (j1, j2):
        assert v[j + 1:j + 40].max() > 1.0                # and on again once the way is clear
