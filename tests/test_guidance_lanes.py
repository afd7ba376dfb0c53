"""Lanes mode on our campus net (real sumolib router, the shipped net and grid): snapping, routing, lanes, smoothing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import cosim.bus.messages  # noqa: F401  (registers the bus types)
from cosim.bus.codec import decode, encode
from cosim.guidance import PlanningError, plan_route
from cosim.guidance.lane_route import SNAP_MAX_DISTANCE_M
from cosim.guidance.lanes_mode import min_turn_radius_m
from cosim.scenario import PlannerConfig, VehicleConfig, load_scenario
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import load_lane_network
from cosim.world.polyline import project_point

from conftest import PROJECT_ROOT as ROOT


@pytest.fixture(scope="module")
def campus():
    return (OccupancyGrid.load(ROOT / "maps" / "campus"),
            load_lane_network(ROOT / "sumo_nets" / "campus" / "campus.net.xml"))


LANES = PlannerConfig(mode="lanes")
CAR = VehicleConfig()


def _lane_distance(lanes, lane_id: str, p: np.ndarray) -> float:
    return project_point(lanes.shape(lanes.lane_ids.index(lane_id)), p)[0]


def test_the_campus_route_follows_its_lanes_and_junction_connections(campus):
    grid, lanes = campus
    sc = load_scenario("campus_lights_stops")
    res = plan_route(grid, np.asarray(sc.route.checkpoints), sc.route.start_heading_rad, sc.route.end_heading_rad,
                     LANES, CAR, lanes=lanes)
    m = res.metrics
    assert res.mode == "lanes" and m.on_road and m.checkpoints_skipped == []
    assert m.initial_orientation_error_deg < 0.5 and m.final_orientation_error_deg < 0.5
    # SUMO's route: east on the avenue, north on the east street, west on the north street
    assert res.extras["edges"][0] == "r5a" and res.extras["edges"][-1] == "-r2aaa"
    internal = [l for l in res.extras["lanes"] if l.startswith(":")]
    assert len(internal) == len(res.extras["edges"]) - 1        # one connection per junction passed
    # every sample within the corridor of the nearest lane taken (internal lanes included)
    taken = [lanes.shape(lanes.lane_ids.index(l)) for l in res.extras["lanes"]]
    xy = res.path.xy[::20]
    off = np.array([min(project_point(t, p)[0] for t in taken) for p in xy])
    assert off.max() < 0.75 * 3.1 and np.sqrt(np.mean(off ** 2)) < 0.15, (off.max(), np.sqrt(np.mean(off ** 2)))
    # within the car's turning radius everywhere (the drawn net's corners leave room in the lane)
    assert res.extras["max_curvature_per_m"] <= 1.0 / min_turn_radius_m(CAR) + 1e-3
    # the lanes' speed limits: the 10 km/h lane of the north street caps the predicted speed
    v = res.path.v_hat * CAR.max_speed_mps
    slow = res.extras["lane_speed_mps"] < 3.0
    assert slow.any() and v[slow].max() <= 2.78 + 1e-6
    # the path's checkpoints are the snapped ones, on their lane's centre line
    assert _lane_distance(lanes, "r5a_2", res.path.checkpoints_xy[0]) < 1e-9
    assert _lane_distance(lanes, "-r2aaa_1", res.path.checkpoints_xy[-1]) < 1e-9


@pytest.mark.parametrize("heading_deg, lane", [(0.0, "r5a_2"), (180.0, "-r5a_2")])
def test_a_checkpoint_on_the_centre_line_snaps_to_the_lane_of_its_heading(campus, heading_deg, lane):
    grid, lanes = campus
    h = math.radians(heading_deg)
    start = np.array([70.0, 150.0])                        # the avenue's centre line
    goal = start + 15.0 * np.array([math.cos(h), math.sin(h)])
    res = plan_route(grid, np.array([start, goal]), h, h, LANES, CAR, lanes=lanes)
    assert res.extras["lanes"] == [lane]
    assert res.path.xy[0, 1] == pytest.approx(lanes.shape(lanes.lane_ids.index(lane))[0, 1])
    assert abs(res.metrics.distance_m - 15.0) < 0.05


def test_a_checkpoint_far_from_every_lane_names_itself_the_distance_and_the_nearest_lane(campus):
    grid, lanes = campus
    with pytest.raises(PlanningError) as e:
        plan_route(grid, np.array([[60.0, 148.7], [120.0, 200.0]]), 0.0, 0.0, LANES, CAR, lanes=lanes)
    msg = str(e.value)
    assert "checkpoint 1 at (120.00, 200.00) m" in msg and "nearest car lane is" in msg
    assert f"within {SNAP_MAX_DISTANCE_M:.0f} m" in msg and "route.checkpoints" in msg


def test_a_headed_checkpoint_against_every_near_lane_is_an_error(campus):
    grid, lanes = campus
    # the east street runs north-south: a goal heading east has no lane within 60 deg
    with pytest.raises(PlanningError, match=r"checkpoint 1 .*within 60 deg of its heading 0 deg"):
        plan_route(grid, np.array([[60.0, 148.7], [260.0, 200.0]]), 0.0, 0.0, LANES, CAR, lanes=lanes)


def test_no_u_turn_on_a_two_way_street_the_route_goes_around_the_block(campus):
    grid, lanes = campus
    # start east on the avenue, goal 10 m on in the westbound lane: a U-turn would be 13 m
    res = plan_route(grid, np.array([[60.0, 148.7], [70.0, 151.3]]), 0.0, math.pi, LANES, CAR, lanes=lanes)
    assert res.metrics.distance_m > 150.0 and res.metrics.on_road
    turnarounds = {lanes.lane_ids[int(v)] for c, d in enumerate(lanes.conn_dir) if d == "t" for v in lanes.via(c)}
    assert turnarounds and not turnarounds & set(res.extras["lanes"])
    # the drawn campus's square junction corners cut into two right turns' internal lanes (the grid is
    # what the car must keep off): there the fit is tighter than the car's radius, and says so
    assert res.extras["max_curvature_per_m"] < 1.6 / min_turn_radius_m(CAR)
    assert any("tighter than the car's minimum turning radius" in w for w in res.warnings)


def test_lanes_mode_without_a_net_says_so(campus):
    grid, _ = campus
    with pytest.raises(PlanningError, match="needs the map 'campus'.s SUMO net.*planner.mode = 'grid'"):
        plan_route(grid, np.array([[60.0, 148.7], [90.0, 148.7]]), 0.0, 0.0, LANES, CAR, lanes=None)


def test_default_is_grid_by_its_old_name(campus):
    grid, _ = campus
    cps = np.array([[60.0, 147.5], [120.0, 147.5]])
    a = plan_route(grid, cps, 0.0, 0.0, PlannerConfig(mode="default"), CAR)
    b = plan_route(grid, cps, 0.0, 0.0, PlannerConfig(mode="grid"), CAR)
    assert np.array_equal(a.path.xy, b.path.xy)


def test_the_lane_network_travels_by_value_and_plans_the_same(campus):
    grid, lanes = campus
    copy = decode(encode(lanes))
    assert copy.lane_ids == lanes.lane_ids and np.array_equal(copy.points, lanes.points)
    sc = load_scenario("campus_lights_stops")
    args = (grid, np.asarray(sc.route.checkpoints), sc.route.start_heading_rad, sc.route.end_heading_rad, LANES, CAR)
    assert np.array_equal(plan_route(*args, lanes=lanes).path.xy, plan_route(*args, lanes=copy).path.xy)


def test_turnarounds_are_routable_only_for_a_car_that_can_turn_in_them(campus):
    from cosim.guidance.lanes_mode import lane_graph

    _, lanes = campus
    t = np.array([d == "t" for d in lanes.conn_dir])
    gap = np.array([np.hypot(*(lanes.shape(int(lanes.conn_to_lane[c]))[0] - lanes.shape(int(lanes.conn_from_lane[c]))[-1]))
                    for c in range(len(t))])
    assert t.any() and gap[t].max() < 2 * min_turn_radius_m(CAR)           # the campus's are 3.1-3.3 m wide
    assert not lane_graph(lanes, min_turn_radius_m(CAR)).connection_usable[t].any()
    assert lane_graph(lanes, 0.5 * gap[t].min()).connection_usable[t].all()
    assert lane_graph(lanes, min_turn_radius_m(CAR)).connection_usable[~t].all()


def test_the_nearest_lane_of_each_sample_is_the_lane_of_its_nearest_centre_line_point():
    """Lane per sample by K nearest per stretch, as a nearest-point search of every sample gives it."""
    from cosim.guidance.lanes_mode import _nearest_lane

    rng = np.random.default_rng(11)
    # out along y = 0 and back along y = 3.2 (the opposite lane), lanes of 15-40 m, points 0.1 m apart
    out_x = np.arange(0.0, 300.0, 0.1)
    points = np.vstack([np.column_stack([out_x, np.zeros_like(out_x)]),
                        np.column_stack([out_x[::-1], np.full_like(out_x, 3.2)])])
    cuts = np.cumsum(rng.uniform(150, 400, 40)).astype(int)
    point_lane = np.searchsorted(cuts, np.arange(len(points)), side="right")
    # samples 0.05 m apart along a path weaving up to 1.5 m off the centre line, a few far off it
    s = np.arange(0.0, 600.0, 0.05)
    base = np.array([np.interp(s, np.arange(len(points)) * 0.1, points[:, k]) for k in range(2)]).T
    queries = base + rng.normal(0.0, 0.4, base.shape).clip(-1.5, 1.5)
    queries[rng.choice(len(queries), 30, replace=False)] += [0.0, 2.5]
    want = np.empty(len(queries), int)
    for i0 in range(0, len(queries), 500):   # brute force in blocks
        q = queries[i0:i0 + 500]
        want[i0:i0 + 500] = point_lane[np.argmin(((q[:, None, :] - points[None]) ** 2).sum(axis=2), axis=1)]
    got = _nearest_lane(points, point_lane, queries)
    assert np.array_equal(got, want)
    assert len(np.unique(got)) > 15
