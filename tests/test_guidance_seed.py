"""Seed compatibility: the seed's stored safety matrix, Dijkstra route and smoothed path, reproduced.

The seed data is read in place from ../shared/seed_maps (never copied). car_track's stored route
was made with safe 1.0 / forbidden 1.5 m; its stored safe matrix with the defaults 0.5 / 1.0 m.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io as sio

from cosim.guidance.safety import seed_safety_matrix
from cosim.guidance.seed import grid_gap_px, orientation_to_move, seed_plan, seed_smooth, snap_point

ROUTE_PARAMS = {"IST_campus": (0.5, 1.0), "car_track": (1.0, 1.5)}


def _mat(folder, name, key):
    return sio.loadmat(folder / f"{name}.mat", mat_dtype=True)[key]


@pytest.fixture(scope="module", params=["IST_campus", "car_track"])
def seed_map(request, seed_maps_dir):
    folder = seed_maps_dir / request.param
    occ = _mat(folder, "occupancy_matrix", "occupancy_matrix").astype(np.uint8)
    s = float(_mat(folder, "map_information", "meters_from_MAP").ravel()[0])
    return request.param, folder, occ, s


def test_safety_matrix_matches_stored(seed_map):
    name, folder, occ, s = seed_map
    ref = _mat(folder, "safe_matrix", "safe_matrix")
    safe = seed_safety_matrix(occ, s, 0.5, 1.0)
    assert safe.dtype == np.uint8
    assert safe.shape == ref.shape
    assert np.array_equal(safe.astype(float), ref)
    assert safe.max() == 255


def test_snapping_matches_stored_grid_points(seed_map):
    name, folder, occ, s = seed_map
    pts = _mat(folder, "path_points", "path_points")
    grid = _mat(folder, "path_points_grid", "points")
    gap = grid_gap_px(s)
    assert gap == {"IST_campus": 5, "car_track": 4}[name]
    snapped = np.array([snap_point(p, occ, gap) for p in pts], dtype=float)
    assert np.array_equal(snapped, grid)


def test_route_and_smoothed_path_match_stored(seed_map):
    name, folder, occ, s = seed_map
    ds, df = ROUTE_PARAMS[name]
    pts = _mat(folder, "path_points", "path_points")
    ori = _mat(folder, "path_orientation", "path_orientation").ravel()
    run_ref = _mat(folder, "run_points", "run_points")
    path_ref = _mat(folder, "sampled_path_0.05_meters", "sampled_path")
    safe = seed_safety_matrix(occ, s, ds, df)
    route = seed_plan(occ, safe, s, pts, ori[0], ori[1], loss="velocity")
    assert route.reached and route.warnings == []
    assert np.array_equal(route.run_points_px, run_ref)
    assert np.array_equal(route.checkpoints_px, _mat(folder, "checkpoints", "checkpoints"))
    path = seed_smooth(route.run_points_px, route.checkpoints_px, s, 0.05, 10.0)
    assert path.shape == path_ref.shape
    assert np.abs(path - path_ref).max() < 1e-9


def test_orientation_rounding():
    assert [orientation_to_move(a) for a in (0, 22.4, 22.5, 60, 90, 180, 270, 315, 337.5, -22.5)] == \
        [2, 2, 1, 1, 0, 6, 4, 3, 2, 3]
