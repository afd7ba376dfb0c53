"""Lanes mode on a shipped OSM campus (uce_quito.osm imported with real netconvert): seeded routes between
random car lanes, planned along SUMO's route, on the road, as long as SUMO's route."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from cosim.guidance import plan_route
from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m
from cosim.scenario import PlannerConfig, VehicleConfig
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import load_lane_network

from conftest import PROJECT_ROOT

sys.path.insert(0, str(PROJECT_ROOT / "benchmarks"))
from lane_routes import import_osm_campus, pick_routes  # noqa: E402

CAR = VehicleConfig()


@pytest.fixture(scope="module")
def quito(tmp_path_factory, osm_dir):
    map_dir, net_file = import_osm_campus("uce_quito.osm", tmp_path_factory.mktemp("osm"), "quito")
    return OccupancyGrid.load(map_dir), load_lane_network(net_file)


def test_seeded_routes_follow_sumo_s_route_on_the_road(quito):
    grid, lanes = quito
    routes = pick_routes(lanes, lane_graph(lanes, min_turn_radius_m(CAR)), 3, 5, 300.0, 800.0)
    assert len(routes) == 5
    for r in routes:
        res = plan_route(grid, np.array([r.start_xy, r.goal_xy]), r.start_heading_rad, r.goal_heading_rad,
                         PlannerConfig(mode="lanes"), CAR, lanes=lanes)
        m = res.metrics
        assert m.on_road and m.checkpoints_skipped == [], (r, res.warnings)
        # the lane route's length (SUMO's route along the lanes taken), smoothed a little shorter
        assert 0.97 * r.route_m < m.distance_m <= r.route_m + 0.5, (r, m.distance_m)
        # the path leaves and arrives along the lanes (the plan's orientation errors are medians over the
        # first 1 m / last 2 m, which a curving lane bends by up to 15 deg)
        for h_path, h_lane in ((res.path.heading[0], r.start_heading_rad), (res.path.heading[-1], r.goal_heading_rad)):
            assert abs(math.remainder(h_path - h_lane, 2 * math.pi)) < math.radians(6.0)
        assert res.extras["edges"][0] == lanes.edge_ids[lanes.lane_edge[lanes.lane_ids.index(r.start_lane)]]
        assert res.extras["edges"][-1] == lanes.edge_ids[lanes.lane_edge[lanes.lane_ids.index(r.goal_lane)]]
        assert m.plan_time_s < 2.0
