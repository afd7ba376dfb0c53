"""SUMO knows the ego's approach: with the planned lane route as its SUMO route, traffic on a minor road
waits for the ego at a priority junction; the link facts SUMO gives for the ego's next link."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.scenario import scenario_from_dict
from cosim.traffic import SumoBridge
from cosim.world.grid import OccupancyGrid
from cosim.world.net_lanes import read_net
from cosim.world.osm import import_osm
from cosim.world.state import VehicleState

from sumo_helpers import osm_xml

#: a secondary road west-east through node 2 (priority), a residential road south-north across it (minor)
T_NODES = {1: (0, 0, {}), 2: (200, 0, {}), 3: (400, 0, {}), 4: (200, -150, {}), 5: (200, 150, {})}
T_WAYS = [(100, [1, 2, 3], {"highway": "secondary", "sidewalk": "no"}),
          (101, [4, 2, 5], {"highway": "residential", "sidewalk": "no"})]


@pytest.fixture(scope="module")
def priority_cross(tmp_path_factory):
    root = tmp_path_factory.mktemp("priority_cross")
    (root / "cross.osm").write_text(osm_xml(T_NODES, T_WAYS))
    r = import_osm(root / "cross.osm", "cross", resolution_m=0.25, out_root=root / "out")
    return r.net_file, OccupancyGrid.load(r.map_dir)


def _drive(net_file, grid, route_edges):
    """The ego east along the major road at 8 m/s (moved like the FMU's pose); a car north on the minor road
    timed to meet it at the junction. Returns the minor car's lowest speed before the ego passed, and the facts."""
    y = float(np.mean([p[1] for p in read_net(net_file).getLane("100#0_0").getShape()]))
    sc = scenario_from_dict({"traffic": {"vehicles_per_hour": 0, "persons_per_hour": 0}})
    facts = []
    with SumoBridge(net_file, grid, sc) as b:
        st = VehicleState(x=80.0, y=y, theta=0.0, v=8.0)
        b.start(np.array([[80.0, y], [400.0, y]]), st, route_edges=route_edges)
        b.add_vehicle("minor", ["101#0", "101#1"], depart_pos_m=40.0, depart_speed="8")
        v_min = np.inf
        while st.x < 195.0:                       # until the ego's rear axle reaches the junction
            snap = b.step()
            facts.append(snap.ego_link)
            v_min = min(v_min, b.api.vehicle.getSpeed("minor"))
            st = VehicleState(x=st.x + 0.8, y=y, theta=0.0, v=8.0)
            b.move_ego(st)
        route = b.ego_route
    return v_min, facts, route


def test_a_car_on_the_minor_road_waits_for_the_ego(priority_cross):
    net_file, grid = priority_cross
    v_min, facts, route = _drive(net_file, grid, ["100#0", "100#1"])
    assert route == ["100#0", "100#1"]
    assert v_min < 0.1                            # it stopped at its line for the ego
    seen = [f for f in facts if f is not None]
    assert seen and {f.state for f in seen} == {"M"} and seen[0].junction_id == "2"
    foes = [x for f in seen for x in f.foes]
    assert {x.foe_id for x in foes} == {"minor"} and not any(x.ego_must_yield for x in foes)


def test_without_the_route_past_the_junction_sumo_does_not_see_the_ego_coming(priority_cross):
    """The known SUMO behaviour the route above is for: a one-edge route hides the ego from junction foes."""
    net_file, grid = priority_cross
    v_min, facts, _ = _drive(net_file, grid, ["100#0"])
    assert v_min > 3.0 and all(f is None for f in facts[:100])
