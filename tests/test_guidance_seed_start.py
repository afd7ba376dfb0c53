"""Seed mode: the path's start heading is where the path goes, not the seed spline's first sub-pixel step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.report.plan_plot import plan_scenario
from cosim.scenario import load_scenario
from cosim.world.seed_import import import_seed


@pytest.mark.parametrize("name", ["IST_campus", "car_track"])
def test_seed_path_starts_along_the_start_heading(tmp_path, seed_maps_dir, name):
    _, _, scen = import_seed(seed_maps_dir / name, name, tmp_path / "maps", tmp_path / "scenarios", build_net=False)
    sc = load_scenario(scen)
    _, result = plan_scenario(sc, scen.parent)
    path = result.path
    start = sc.route.start_heading_rad
    err = abs(math.remainder(path.heading[0] - start, 2 * math.pi))
    assert err < math.radians(25), (name, math.degrees(path.heading[0]), sc.route.start_heading_deg)
    # the first metre of the path runs along heading[0]
    ahead = path.xy[path.s_m <= 1.0 + 1e-9][-1] - path.xy[0]
    assert np.dot(ahead, [math.cos(path.heading[0]), math.sin(path.heading[0])]) > 0.8 * np.linalg.norm(ahead)
    # the samples are the seed's, unchanged (its figures count the spur)
    assert len(path.xy) == {"IST_campus": 7850, "car_track": 6227}[name]
