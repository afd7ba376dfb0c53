"""Default-mode planner: stays off forbidden cells, holds the headings, checkpoint rules, loss choice,
determinism; seed mode through plan_route. Synthetic maps are built in memory; seed maps are read
from ../shared; our maps (maps/track, maps/campus) are planned through their scenarios."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.io as sio
from scipy import ndimage

from cosim.guidance import PlanningError, forbidden_distance_m, plan_route
from cosim.scenario import (PlannerConfig, ScenarioError, VehicleConfig, load_scenario, resolve_map_dir,
                            scenario_folder)
from cosim.world.grid import OccupancyGrid

RES = 0.2
VEHICLE = VehicleConfig()
KAPPA_MAX = math.tan(VEHICLE.max_steer_rad) / VEHICLE.wheelbase_m


def _grid(width_m: float, height_m: float, rects_m, code: int = 1) -> OccupancyGrid:
    """Grid with its bottom-left cell centre at (0, 0); rects (x0, y0, x1, y1) in metres become road."""
    h, w = int(round(height_m / RES)), int(round(width_m / RES))
    g = OccupancyGrid(np.zeros((h, w), np.uint8), RES, (0.0, (h - 1) * RES), name="synthetic")
    for x0, y0, x1, y1 in rects_m:
        paint(g, (x0, y0, x1, y1), code)
    return g


def paint(g: OccupancyGrid, rect, code: int) -> None:
    x0, y0, x1, y1 = rect
    r0, c0 = g.world_to_cell(np.array([x0, y1]))
    r1, c1 = g.world_to_cell(np.array([x1, y0]))
    g.codes[max(r0, 0):r1 + 1, max(c0, 0):c1 + 1] = code


def assert_clear_of_forbidden(grid: OccupancyGrid, xy: np.ndarray, forbidden_m: float) -> None:
    """Independent check (scipy's EDT): every sample's cell is farther than forbidden from off-road."""
    road = np.pad(grid.codes != 0, 1)
    dist = ndimage.distance_transform_edt(road)[1:-1, 1:-1] * grid.resolution_m
    rc = grid.world_to_cell(xy)
    assert (rc >= 0).all() and (rc[:, 0] < grid.height).all() and (rc[:, 1] < grid.width).all()
    d = dist[rc[:, 0], rc[:, 1]]
    assert d.min() > forbidden_m - 1e-6, f"sample at {xy[np.argmin(d)]} only {d.min():.3f} m from off-road"


def heading_error_deg(a: float, b: float) -> float:
    return abs(math.degrees(math.atan2(math.sin(a - b), math.cos(a - b))))


# ----------------------------------------------------------------------------- headings
@pytest.mark.parametrize("start_deg,end_deg", [(0, 90), (45, -135), (30, 100), (-160, 12.5), (200, 67)])
def test_start_and_end_headings_within_3_deg_16_headings(start_deg, end_deg):
    g = _grid(60, 60, [(2, 2, 58, 58)])
    pc = PlannerConfig(headings=16)
    cps = np.array([[20.0, 30.0], [42.0, 28.0]])
    r = plan_route(g, cps, math.radians(start_deg), math.radians(end_deg), pc, VEHICLE)
    m = r.metrics
    assert m.initial_orientation_error_deg < 3.0
    assert m.final_orientation_error_deg < 3.0
    # the samples themselves, not only the statistic
    assert heading_error_deg(r.path.heading[0], math.radians(start_deg)) < 3.0
    assert heading_error_deg(r.path.heading[-1], math.radians(end_deg)) < 3.0
    assert np.allclose(r.path.xy[0], cps[0]) and np.allclose(r.path.xy[-1], cps[-1])
    assert m.on_road and r.checkpoints_skipped == []
    spacing = np.hypot(*np.diff(r.path.xy, axis=0).T)
    assert np.allclose(spacing[:-1], 0.05, atol=1e-3) and spacing[-1] <= 0.05 + 1e-9
    assert abs(r.path.s_m[-1] - m.distance_m) < 1e-9
    assert len(r.path) == m.n_samples


def test_eight_headings_also_hold_off_compass_headings():
    g = _grid(60, 60, [(2, 2, 58, 58)])
    r = plan_route(g, np.array([[20.0, 30.0], [42.0, 28.0]]), math.radians(30), math.radians(100),
                   PlannerConfig(headings=8), VEHICLE)
    assert r.metrics.initial_orientation_error_deg < 3.0 and r.metrics.final_orientation_error_deg < 3.0


# ----------------------------------------------------------------------------- checkpoint rules
def _islands():
    # a U-shaped road (west, south, east arms) plus an island not joined to it
    return _grid(80, 60, [(5, 5, 15, 55), (5, 5, 60, 15), (50, 5, 60, 55), (68, 30, 78, 55)])


def test_unreachable_intermediate_checkpoint_is_skipped_with_a_warning():
    g = _islands()
    cps = np.array([[10.0, 50.0], [73.0, 45.0], [55.0, 50.0]])
    r = plan_route(g, cps, math.radians(-90), math.radians(90), PlannerConfig(), VEHICLE)
    assert r.checkpoints_skipped == [1]
    assert r.metrics.checkpoints_skipped == [1]
    assert any("checkpoint 1" in w and "skipped" in w for w in r.warnings)
    assert np.allclose(r.path.xy[-1], cps[2])
    assert r.metrics.on_road


def test_unreachable_last_checkpoint_plans_to_the_previous_one():
    g = _islands()
    cps = np.array([[10.0, 50.0], [55.0, 50.0], [73.0, 45.0]])
    r = plan_route(g, cps, math.radians(-90), math.radians(0), PlannerConfig(), VEHICLE)
    assert r.checkpoints_skipped == [2]
    assert any("last checkpoint 2" in w and "ends at checkpoint 1" in w for w in r.warnings)
    assert np.hypot(*(r.path.xy[-1] - cps[1])) < 1e-9
    assert len(r.path.checkpoints_xy) == 2


def test_unreachable_first_leg_is_an_error():
    g = _islands()
    with pytest.raises(PlanningError, match="checkpoint 1"):
        plan_route(g, np.array([[10.0, 50.0], [73.0, 45.0]]), math.radians(-90), 0.0, PlannerConfig(), VEHICLE)


@pytest.mark.parametrize("mode", ["default", "seed"])
def test_checkpoint_off_road_or_off_map_is_an_error_naming_it(mode):
    g = _islands()
    pc = PlannerConfig(mode=mode)
    with pytest.raises(PlanningError, match=r"checkpoint 1 at \(30\.00, 40\.00\) m is off the road"):
        plan_route(g, np.array([[10.0, 50.0], [30.0, 40.0]]), 0.0, 0.0, pc, VEHICLE)
    with pytest.raises(PlanningError, match=r"checkpoint 0 .* off the map"):
        plan_route(g, np.array([[-10.0, 50.0], [10.0, 40.0]]), 0.0, 0.0, pc, VEHICLE)


def test_checkpoint_on_a_road_too_narrow_is_an_error_with_the_fix():
    g = _grid(60, 30, [(5, 5, 55, 15), (40, 20, 55, 21)])  # second road 1.2 m wide: no admissible cell
    with pytest.raises(PlanningError, match="checkpoint 1 .*forbidden_distance_m"):
        plan_route(g, np.array([[10.0, 10.0], [45.0, 20.5]]), 0.0, 0.0, PlannerConfig(), VEHICLE)


# ----------------------------------------------------------------------------- loss
def _narrow_vs_wide():
    # left and right wide bars joined by a wide road across the top (long way round) and a
    # 2.4 m road along the bottom (short way); start and goal in the bars' lower ends
    return _grid(60, 30, [(0, 0, 10, 28), (50, 0, 60, 28), (0, 18, 60, 28), (10, 3.8, 50, 6.2)])


@pytest.mark.parametrize("mode", ["default", "seed"])
def test_velocity_loss_prefers_the_wider_road(mode):
    g = _narrow_vs_wide()
    cps = np.array([[5.0, 5.0], [55.0, 5.0]])
    pc = PlannerConfig(mode=mode, loss="velocity", safe_distance_m=1.0, forbidden_distance_m=0.95)
    r = plan_route(g, cps, math.radians(90), math.radians(-90), pc, VEHICLE)
    assert r.path.xy[:, 1].max() > 18.0, "velocity loss took the narrow road"
    if mode == "seed":
        # the seed's distance loss weighs only the last cell: it takes the short narrow road
        rd = plan_route(g, cps, math.radians(90), math.radians(-90), dataclasses.replace(pc, loss="distance"),
                        VEHICLE)
        assert rd.path.xy[:, 1].max() < 10.0
        assert rd.metrics.distance_m < r.metrics.distance_m


def test_narrow_road_is_used_when_it_is_the_only_one():
    g = _grid(60, 30, [(0, 0, 10, 28), (50, 0, 60, 28), (10, 3.8, 50, 6.2)])
    cps = np.array([[5.0, 5.0], [55.0, 5.0]])
    pc = PlannerConfig(safe_distance_m=1.0, forbidden_distance_m=0.95)
    r = plan_route(g, cps, 0.0, 0.0, pc, VEHICLE)
    assert r.metrics.on_road and r.path.xy[:, 1].max() < 10.0
    assert_clear_of_forbidden(g, r.path.xy, 0.95)


# ----------------------------------------------------------------------------- determinism, keys
def test_planning_is_deterministic():
    g = _islands()
    cps = np.array([[10.0, 50.0], [30.0, 10.0], [55.0, 50.0]])
    pc = PlannerConfig(headings=16)
    a = plan_route(g, cps, math.radians(-90), math.radians(90), pc, VEHICLE)
    b = plan_route(g, cps, math.radians(-90), math.radians(90), pc, VEHICLE)
    assert np.array_equal(a.path.xy, b.path.xy)
    assert np.array_equal(a.path.heading, b.path.heading)
    assert np.array_equal(a.route_xy, b.route_xy)
    ja, jb = a.metrics.to_json(), b.metrics.to_json()
    ja.pop("plan_time_s"), jb.pop("plan_time_s")
    assert ja == jb
    # the path passes through the intermediate checkpoint itself
    assert np.hypot(*(a.path.xy - cps[1]).T).min() < 0.03
    assert a.metrics.on_road


def test_metrics_json_has_exactly_the_design_keys():
    g = _islands()
    r = plan_route(g, np.array([[10.0, 50.0], [55.0, 50.0]]), math.radians(-90), math.radians(90),
                   PlannerConfig(), VEHICLE)
    keys = ["distance_m", "predicted_duration_s", "mean_velocity_kmh", "speed_kmh",
            "initial_orientation_error_deg", "final_orientation_error_deg", "plan_time_s", "n_samples",
            "sample_spacing_m", "checkpoints_skipped", "on_road"]
    j = r.metrics.to_json()
    assert list(j) == keys
    m = r.metrics
    assert m.predicted_duration_s > m.distance_m / (VEHICLE.max_speed_mps)
    assert abs(m.mean_velocity_kmh - 3.6 * m.distance_m / m.predicted_duration_s) < 1e-9
    assert abs(m.speed_kmh - 3.6 * 45.0 / m.predicted_duration_s) < 1e-6
    assert 0 < m.plan_time_s < 5


def test_forbidden_distance_default_is_half_width_plus_margin():
    assert forbidden_distance_m(PlannerConfig(), VEHICLE) == pytest.approx(1.508 / 2 + 0.2)
    assert forbidden_distance_m(PlannerConfig(mode="seed"), VEHICLE) == 1.0
    assert forbidden_distance_m(PlannerConfig(forbidden_distance_m=0.3), VEHICLE) == 0.3


def test_stop_sign_zone_adds_a_stop_to_the_prediction():
    plain = _grid(60, 20, [(0, 5, 60, 15)])
    marked = _grid(60, 20, [(0, 5, 60, 15)])
    paint(marked, (30, 5, 32, 15), 4)
    cps = np.array([[5.0, 10.0], [55.0, 10.0]])
    a = plan_route(plain, cps, 0.0, 0.0, PlannerConfig(), VEHICLE)
    b = plan_route(marked, cps, 0.0, 0.0, PlannerConfig(), VEHICLE)
    assert b.metrics.predicted_duration_s > a.metrics.predicted_duration_s + 3.0
    assert a.path.v_hat.max() == pytest.approx(1.0)
    i = np.argmin(np.abs(b.path.xy[:, 0] - 30.0))
    assert b.path.v_hat[i - 2:i + 3].min() < 0.05


# ----------------------------------------------------------------------------- seed maps
def _seed_grid(folder):
    occ = sio.loadmat(folder / "occupancy_matrix.mat", mat_dtype=True)["occupancy_matrix"].astype(np.uint8)
    s = float(sio.loadmat(folder / "map_information.mat")["meters_from_MAP"].ravel()[0])
    grid = OccupancyGrid(occ, s, (0.0, (occ.shape[0] - 1) * s), name=folder.name)
    pts = sio.loadmat(folder / "path_points.mat", mat_dtype=True)["path_points"]
    ori = sio.loadmat(folder / "path_orientation.mat", mat_dtype=True)["path_orientation"].ravel()
    xy = grid.cell_to_world(np.column_stack([pts[:, 1] - 1, pts[:, 0] - 1]))
    return grid, xy, math.radians(ori[0]), math.radians(ori[1])


@pytest.mark.parametrize("name", ["IST_campus", "car_track"])
@pytest.mark.parametrize("headings", [8, 16])
def test_default_path_never_enters_forbidden_cells_on_seed_maps(seed_maps_dir, name, headings):
    grid, xy, a0, a1 = _seed_grid(seed_maps_dir / name)
    pc = PlannerConfig(headings=headings)
    r = plan_route(grid, xy, a0, a1, pc, VEHICLE)
    assert r.metrics.on_road and r.checkpoints_skipped == []
    assert_clear_of_forbidden(grid, r.path.xy, forbidden_distance_m(pc, VEHICLE))
    assert r.metrics.initial_orientation_error_deg < 3.0 and r.metrics.final_orientation_error_deg < 3.0
    # within the car's minimum turning radius L / tan(max steer) = 2.2 m
    assert np.abs(r.path.curvature).max() <= KAPPA_MAX * 1.02
    # the seed's routes are 392 m and 311 m; ours may be a little shorter, never much longer
    assert r.metrics.distance_m < {"IST_campus": 400.0, "car_track": 320.0}[name]


@pytest.mark.parametrize("name,ds,df", [("IST_campus", 0.5, 1.0), ("car_track", 1.0, 1.5)])
def test_seed_mode_through_plan_route_reproduces_the_stored_path(seed_maps_dir, name, ds, df):
    folder = seed_maps_dir / name
    grid, xy, a0, a1 = _seed_grid(folder)
    pc = PlannerConfig(mode="seed", safe_distance_m=ds, forbidden_distance_m=df)
    r = plan_route(grid, xy, a0, a1, pc, VEHICLE)
    run_ref = sio.loadmat(folder / "run_points.mat", mat_dtype=True)["run_points"]
    path_ref = sio.loadmat(folder / "sampled_path_0.05_meters.mat")["sampled_path"]
    assert np.array_equal(r.extras["run_points_px"], run_ref)
    ref_xy = grid.cell_to_world(path_ref[:, ::-1] - 1.0)
    assert np.abs(r.path.xy - ref_xy).max() < 1e-9
    # the seed's Table XI distance is the length of its sampled path (IST: 392.42 m)
    ref_len = {"IST_campus": 392.4228, "car_track": 311.3569}[name]
    assert abs(r.metrics.distance_m - ref_len) < 1e-3
    assert len(r.path) == len(path_ref)
    # the Dijkstra's own printed distance (G9) is longer: it counts grid steps
    assert r.extras["dijkstra_distance_m"] > r.metrics.distance_m


# ----------------------------------------------------------------------------- our maps
@pytest.mark.parametrize("scenario", ["track_basic", "campus_lights_stops", "campus_gps_pedestrians"])
def test_default_path_never_enters_forbidden_cells_on_our_maps(scenario):
    try:
        sc = load_scenario(scenario)
        grid = OccupancyGrid.load(resolve_map_dir(sc, scenario_folder(scenario)))
    except (ScenarioError, FileNotFoundError) as e:  # the map/scenario belongs to the world part
        pytest.skip(f"{scenario}: {e}")
    for headings in (8, 16):
        pc = dataclasses.replace(sc.planner, headings=headings)
        r = plan_route(grid, np.array(sc.route.checkpoints), sc.route.start_heading_rad,
                       sc.route.end_heading_rad, pc, sc.vehicle)
        assert r.metrics.on_road
        assert_clear_of_forbidden(grid, r.path.xy, forbidden_distance_m(pc, sc.vehicle))
        assert r.metrics.final_orientation_error_deg < 3.0
        kappa_max = math.tan(sc.vehicle.max_steer_rad) / sc.vehicle.wheelbase_m
        assert np.abs(r.path.curvature).max() <= kappa_max * 1.02


# ----------------------------------------------------------------------------- compiled cores vs plain Python
def test_compiled_cores_match_the_heapq_baselines():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from plan_baseline import lattice_search_heapq, seed_search_heapq

    from cosim.guidance.core import (LOSS_VELOCITY, LatticeWorkspace, lattice_backtrack, run_lattice_search,
                                     seed_backtrack, seed_search)
    from cosim.guidance.lattice import build_lattice

    rng = np.random.default_rng(7)
    adm = np.ones((150, 150), dtype=bool)
    for _ in range(25):
        r, c = rng.integers(0, 140, 2)
        adm[r:r + 10, c:c + 10] = False
    weight = rng.random(adm.shape) * 0.9
    for headings in (8, 16):
        lat = build_lattice(adm, weight, np.ones(adm.shape), 5, headings)
        goal_node = lat.rows * lat.cols - 1
        args = (lat.edge_ok, lat.weight, lat.mark, lat.moves, lat.move_len, lat.move_angle, lat.max_turn,
                0, 0, 0.0, 0.0, 0.0, True, goal_node, -1, LOSS_VELOCITY, 0.1)
        ws = LatticeWorkspace(lat.rows * lat.cols * headings * 2)
        for wide_turn in (0.6, math.inf, 0.6):  # the workspace is reused: the same answer again
            ok, goal = run_lattice_search(ws, *args, 1.0, wide_turn)
            ok_b, states_b = lattice_search_heapq(*args, wide_turn)
            assert ok and ok_b
            assert list(lattice_backtrack(ws.parent, goal)) == states_b
            assert goal // (2 * headings) == goal_node
    # seed cells: same route (no ties in random weights)
    free = adm[::5, ::5].copy()
    w = np.where(free, weight[::5, ::5], 1.0)
    mark = np.ones(free.shape)
    target = (free.shape[0] - 1, free.shape[1] - 1)
    res = seed_search(free, w != 1.0, w, mark, 0, 0, target[0], target[1], 0.0, 0.0, -1, 0.0, 0.0,
                      True, 2, LOSS_VELOCITY, 1.1)
    ok_b, cells_b = seed_search_heapq(free, w != 1.0, w, mark, (0, 0), target, 2, LOSS_VELOCITY, 1.1)
    assert res[0] and ok_b
    nodes = seed_backtrack(res[3], free.shape[1], 0, target[0] * free.shape[1] + target[1])
    assert [divmod(int(n), free.shape[1]) for n in nodes] == cells_b


# ----------------------------------------------------------------------------- seed-mode checkpoint rules
def test_seed_mode_skipping_rules():
    """Seed G8: a failing intermediate sub-path drops both its checkpoints; a failing last one drops the goal."""
    g = _islands()
    pc = PlannerConfig(mode="seed")
    # 0 -> 1 fine, 1 -> 2 (island) fails, 2 is intermediate: 1 and 2 dropped, re-planned 0 -> 3
    cps = np.array([[10.0, 50.0], [30.0, 10.0], [73.0, 45.0], [55.0, 50.0]])
    r = plan_route(g, cps, math.radians(-90), math.radians(90), pc, VEHICLE)
    assert r.checkpoints_skipped == [1, 2]
    assert any("both dropped" in w for w in r.warnings)
    assert np.allclose(r.path.checkpoints_xy, cps[[0, 3]])
    # the last checkpoint on the island: the route ends at checkpoint 1
    cps = np.array([[10.0, 50.0], [55.0, 50.0], [73.0, 45.0]])
    r = plan_route(g, cps, math.radians(-90), math.radians(90), pc, VEHICLE)
    assert r.checkpoints_skipped == [2]
    assert np.allclose(r.path.checkpoints_xy, cps[:2])
    # nothing from the start: an error
    with pytest.raises(PlanningError, match="checkpoint 0"):
        plan_route(g, np.array([[10.0, 50.0], [73.0, 45.0]]), math.radians(-90), 0.0, pc, VEHICLE)


def test_speed_limit_zone_caps_the_predicted_speed():
    from cosim.world.grid import Zone

    g = _grid(60, 20, [(0, 5, 60, 15)])
    paint(g, (25, 5, 40, 15), 7)
    g.zone_index = (g.codes == 7).astype(np.uint16)
    g.zones = [Zone(index=1, code=7, name="slow", speed_limit_kmh=10.0)]
    r = plan_route(g, np.array([[5.0, 10.0], [55.0, 10.0]]), 0.0, 0.0, PlannerConfig(), VEHICLE)
    inside = (r.path.xy[:, 0] > 25.5) & (r.path.xy[:, 0] < 39.5)
    v_kmh = r.path.v_hat * VEHICLE.max_speed_kmh
    assert v_kmh[inside].max() <= 10.0 + 1e-9
    assert v_kmh[~inside].max() == pytest.approx(VEHICLE.max_speed_kmh)


def test_a_ragged_stop_zone_is_one_stop():
    from cosim.guidance.metrics import STOP_WAIT_S, speed_profile

    s = np.arange(0, 100.0, 0.05)
    codes = np.ones(len(s), dtype=np.uint8)
    codes[(s > 40) & (s < 41)] = 4
    codes[(s > 41.5) & (s < 44)] = 4  # the zone's edge leaves and re-enters it
    codes[(s > 80) & (s < 82)] = 4    # a second zone
    v, n = speed_profile(s, np.zeros(len(s)), codes, 20 / 3.6, 3.3)
    assert n == 2
    assert v[np.argmin(np.abs(s - 40.05))] == 0.0 and v[np.argmin(np.abs(s - 41.55))] > 0.5
    assert STOP_WAIT_S == 3.0
