"""The shipped scenarios: they load, point at our maps, and their routes make sense on those maps."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.report.scenario_check import check_scenario, road_clearance_m, route_length_m
from cosim.scenario import load_scenario
from cosim.world import Code, OccupancyGrid

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ["track_basic", "campus_gps_pedestrians", "campus_lights_stops"]
EVERY_SCENARIO = sorted(p.stem for p in (ROOT / "scenarios").glob("*.toml"))


def _grid(name: str) -> OccupancyGrid:
    return OccupancyGrid.load(ROOT / "maps" / name)


def test_the_three_scenarios_of_the_issue_are_shipped():
    assert set(SHIPPED) <= set(EVERY_SCENARIO)


@pytest.mark.parametrize("name", EVERY_SCENARIO)
def test_shipped_scenario_checks_clean_apart_from_a_missing_net(name):
    from cosim.vehicle import check_vehicle

    rep = check_scenario(ROOT / "scenarios" / f"{name}.toml", vehicle_check=check_vehicle)
    others = [e for e in rep.errors if "has no SUMO net" not in e]
    assert others == [] and rep.warnings == []
    assert rep.grid is not None and rep.scenario.name == name
    assert rep.scenario.transport.kind == "zenoh"


@pytest.mark.parametrize("name", SHIPPED)
def test_checkpoints_are_well_inside_the_road_and_headings_follow_it(name):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    grid = _grid(sc.map)
    cps = np.array(sc.route.checkpoints)
    clearance = road_clearance_m(grid)
    rc = grid.world_to_cell(cps)
    assert np.all(clearance[rc[:, 0], rc[:, 1]] >= 2.0), clearance[rc[:, 0], rc[:, 1]]
    # 10 m ahead of the start along its heading, and 10 m before the goal, are road
    steps = np.arange(1.0, 10.01, 0.5)[:, None]
    for xy, heading_deg, sign in ((cps[0], sc.route.start_heading_deg, 1.0), (cps[-1], sc.route.end_heading_deg, -1.0)):
        u = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
        assert np.all(grid.lookup(xy + sign * steps * u) != Code.OFF_ROAD), (name, xy, heading_deg)
        # ...while 10 m sideways is not (the heading is along the road, not across it)
        side = np.array([-u[1], u[0]])
        assert grid.lookup(xy + 10.0 * side) == Code.OFF_ROAD or grid.lookup(xy - 10.0 * side) == Code.OFF_ROAD


def test_track_basic_runs_through_the_crosswalk_and_the_light():
    sc = load_scenario(ROOT / "scenarios" / "track_basic.toml")
    grid = _grid("track")
    x = sc.route.checkpoints[0][0]
    ys = np.arange(sc.route.checkpoints[0][1], 215.0, 0.2)
    codes = set(grid.lookup(np.stack([np.full_like(ys, x), ys], axis=-1)).tolist())
    assert {Code.CROSSWALK, Code.TRAFFIC_LIGHT} <= codes
    assert sc.traffic.vehicles_per_hour == 0 and sc.traffic.persons_per_hour == 0


def test_campus_scenarios_have_their_events():
    gps = load_scenario(ROOT / "scenarios" / "campus_gps_pedestrians.toml")
    grid = _grid("campus")
    assert gps.events.random_breakup_probability == 0.001 and len(gps.events.pedestrians) >= 2
    # the route (straight north along the avenue) passes both breakup zones
    ys = np.arange(20.0, 245.0, 0.5)
    line = np.stack([np.full_like(ys, 152.5), ys], axis=-1)
    zones = {grid.zone(int(i)).name for i in set(grid.zone_at(line).tolist()) if i}
    assert {"gps_tower_southwest", "gps_tower_northwest"} <= zones
    # every pedestrian starts beside a crosswalk and walks across it
    for p in gps.events.pedestrians:
        u = np.array([math.cos(p.heading_rad), math.sin(p.heading_rad)])
        walk = np.array(p.start) + np.linspace(0, p.distance_m, 200)[:, None] * u
        assert Code.CROSSWALK in grid.lookup(walk)
    lights = load_scenario(ROOT / "scenarios" / "campus_lights_stops.toml")
    assert len(lights.route.checkpoints) == 3
    assert 200.0 <= route_length_m(np.array(lights.route.checkpoints)) <= 400.0
    for sc in (gps, lights):
        assert sc.traffic.vehicles_per_hour == 60 and sc.traffic.persons_per_hour == 60


def test_campus_lights_stops_route_meets_light_stop_speed_zone_and_crosswalk():
    sc = load_scenario(ROOT / "scenarios" / "campus_lights_stops.toml")
    grid = _grid("campus")
    (x0, y0), mid, goal = sc.route.checkpoints
    # the legs along the streets: east on the avenue, north up the east street, west along the north street
    legs = [((x0, y0), (258.0, y0)), ((260.0, y0), (260.0, 260.0)), ((260.0, 260.0), tuple(goal))]
    codes: set[int] = set()
    for a, b in legs:
        t = np.linspace(0, 1, 2000)[:, None]
        pts = np.array(a) + t * (np.array(b) - np.array(a))
        c = grid.lookup(pts)
        assert np.all(c != Code.OFF_ROAD), (a, b)
        codes |= set(c.tolist())
    assert {Code.TRAFFIC_LIGHT, Code.STOP_SIGN, Code.SPEED_LIMIT, Code.CROSSWALK} <= codes
    assert mid[0] == 260.0  # the mid checkpoint lies on the east street leg


def test_net_file_found_beside_a_map_imported_elsewhere(tmp_path):
    """A map imported with --out-root DIR has its net in DIR/sumo_nets/NAME, found from the map folder."""
    from cosim.scenario import resolve_net_file, scenario_from_dict

    _grid("track").save(tmp_path / "maps" / "mine")
    net = tmp_path / "sumo_nets" / "mine" / "mine.net.xml"
    sc = scenario_from_dict({"map": str(tmp_path / "maps" / "mine")})
    assert resolve_net_file(sc, None) is None
    net.parent.mkdir(parents=True)
    net.write_text("<net/>")
    assert resolve_net_file(sc, None) == net.resolve()
    # a project map still resolves to the project's net
    track_net = ROOT / "sumo_nets" / "track" / "track.net.xml"
    assert resolve_net_file(scenario_from_dict({"map": "track"}), None) == track_net
