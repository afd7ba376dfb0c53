"""No deadlock on a road with a lane to pass by (issue 12): behind a car that never moves, the ego waits
:data:`~cosim.tick_rules.BLOCKED_LOG_S`, then the master replans out of the leader's lane where SUMO
allows the change, and the ego passes it to the goal. Real SUMO, real FMU, a netgenerate grid with two
car lanes each way. (The one-lane case, where the run ends ``blocked``, is in
tests/test_scenario_traffic_situations.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master import RunOptions, run_scenario
from cosim.report.runlog import read_log
from cosim.scenario import scenario_from_dict
from cosim.tick_rules import BLOCKED_LOG_S
from cosim.world.sumo_import import import_net
from sumo_helpers import grid_net

#: a car standing for good in the outer eastbound lane of the middle road (A1B1_1, y = 95.2): its lane
#: starts at x = 10.4, so it covers x = 55.9 ... 60.4
STANDING_ROUTES = """<routes>
    <vType id="parked" length="4.5" maxSpeed="10"/>
    <vehicle id="standing" type="parked" depart="0" departPos="45" departSpeed="0" departLane="1">
        <route edges="A1B1 B1C1"/>
        <stop lane="A1B1_1" endPos="50" duration="10000"/>
    </vehicle>
</routes>
"""


LEADER_REAR_X_M, LEADER_FRONT_X_M = 55.9, 60.4


def pass_scenario(map_dir, routes):
    return scenario_from_dict({
        "name": "pass_standing", "map": str(map_dir),
        "route": {"checkpoints": [[15.0, 95.2], [180.0, 95.2]], "start_heading_deg": 0.0, "end_heading_deg": 0.0},
        "vehicle": {"max_speed_kmh": 20.0},
        # controller.stp is the default "auto": tuned on the first (straight) path, and again on the pass's
        # path (a lane change of a few metres, which the straight road's long look-ahead would smooth away)
        "traffic": {"vehicles_per_hour": 0.0, "persons_per_hour": 0.0, "route_file": str(routes)},
        "simulation": {"seed": 1, "end_time_s": 200.0}})


@pytest.fixture(scope="module")
def two_lane_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("twolanes")
    net = grid_net(folder / "two.net.xml", car_lanes=2)
    (folder / "standing.rou.xml").write_text(STANDING_ROUTES)
    return import_net(net, "two", out_root=folder / "out"), folder / "standing.rou.xml"


def test_behind_a_car_that_never_moves_the_ego_changes_lane_after_20_s_and_passes_it(two_lane_map, tmp_path):
    m, routes = two_lane_map
    res = run_scenario(pass_scenario(m.map_dir, routes), tmp_path,
                       RunOptions(transport="inprocess", out=tmp_path / "run", progress=False, plots=False,
                                  animation=False))
    s = res.summary
    assert s["end_reason"] == "goal" and s["reached_goal"], (s["end_reason"], s["warnings"])
    assert s["contacts"] == [] and s["collisions"] == 0
    assert s["sumo_ego_collisions"]["count"] == 0
    events = {e["event"]: e for e in s["events"]}
    assert events["blocked"]["leader"] == "standing" and "blocked_end" not in events
    assert events["pass"]["lane"] == "A1B1_1" and events["pass"]["to_lanes"] == ["A1B1_2"]
    assert events["pass"]["tick"] == events["blocked"]["tick"]
    log = read_log(tmp_path / "run" / "log.csv")
    waited = (log["v_mps"] < 0.05) & (log["reason"] == "vehicle_ahead")
    assert float(np.sum(waited)) * 0.1 == pytest.approx(BLOCKED_LOG_S, abs=1.0)
    # it stood in the outer lane behind the car (front offset 2.8 m + the standstill gap), then drove by with
    # into the inner lane (y = 98.4): beside the car its right side (half width 0.754 m) keeps 0.5 m off the
    # car's left side (y = 96.1); it ends in the goal's outer lane
    x, y = log["x_m"], log["y_m"]
    assert np.all(x[waited] < LEADER_REAR_X_M - 2.8 - 2.0) and np.all(np.abs(y[waited] - 95.2) < 0.2)
    beside = (x > LEADER_REAR_X_M) & (x < LEADER_FRONT_X_M)
    assert beside.any() and np.all(y[beside] - 0.754 - 96.1 > 0.5) and np.all(y[beside] < 98.4 + 0.2)
    assert abs(float(y[-1]) - 95.2) < 0.3 and float(x[-1]) > 175.0


def test_the_lanes_planner_leaves_a_blocked_lane_at_once_or_refuses_when_no_lane_beside_leads_on(tmp_path):
    """The route itself (no SUMO run): the start's lane blocked, the route changes to the neighbour within
    a pass's length (sqrt(6 d R), d = 3.2 m lanes apart, R = 2.2 m: 6.5 m) and back to the goal's lane."""
    from cosim.guidance.lane_route import LaneGraph, LaneRouteError
    from cosim.world.lane_network import load_lane_network

    two = LaneGraph(load_lane_network(grid_net(tmp_path / "two.net.xml", car_lanes=2)), 2.2)
    cps = np.array([[15.0, 95.2], [180.0, 95.2]])
    free = two.route(cps, 0.0, 0.0)
    assert free.lanes == ["A1B1_1", ":B1_16_0", "B1C1_1"] and free.lane_changes == 0
    passing = two.route(cps, 0.0, 0.0, ("A1B1_1",))
    assert passing.lanes[:3] == ["A1B1_1", "A1B1_2", ":B1_16_1"] and passing.lanes[-1] == "B1C1_1"
    assert passing.lane_changes == 2
    xy = passing.xy
    in_inner = xy[(np.abs(xy[:, 1] - 98.4) < 1e-6) & (xy[:, 0] < 90.0)]
    assert float(in_inner[:, 0].min()) == pytest.approx(15.0 + np.sqrt(6.0 * 3.2 * 2.2), abs=0.5)
    # a block elsewhere changes nothing
    assert two.route(cps, 0.0, 0.0, ("A1B1_2",)).lanes == free.lanes
    one = LaneGraph(load_lane_network(grid_net(tmp_path / "one.net.xml", car_lanes=1)), 2.2)
    lane = one.nearest(np.array([15.0, 98.4]), 0.0)
    with pytest.raises(LaneRouteError, match="nothing to pass by"):
        one.route(np.array([[15.0, 98.4], [180.0, 98.4]]), 0.0, 0.0, (one.lanes.lane_ids[lane.lane],))
