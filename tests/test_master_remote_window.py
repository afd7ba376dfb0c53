"""A guidance node elsewhere holds a window of the map: a grid-mode replan beyond it comes with the window
it needs (it failed with "off the map")."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.bus import codec
from cosim.bus.messages import GridMessage, NodeSetup, PlanRequest
from cosim.bus.nodes import make_node
from cosim.errors import CosimError
from cosim.node_inputs import REMOTE_PLAN_MARGIN_M, REMOTE_REPLAN_INSET_M, window_holds
from cosim.scenario import scenario_from_dict, scenario_to_dict
from cosim.world.grid import OccupancyGrid

from sumo_helpers import write_grid_net_map


def test_window_holds_points_inside_its_inset():
    bounds = (0.0, 0.0, 1000.0, 600.0)
    assert window_holds(bounds, np.array([[200.0, 200.0], [800.0, 400.0]]), 150.0)
    assert not window_holds(bounds, np.array([[200.0, 200.0], [900.0, 400.0]]), 150.0)
    assert not window_holds(bounds, np.array([[-5.0, 300.0]]), 0.0)


def test_a_remote_guidance_node_plans_beyond_its_window_once_given_the_new_one(tmp_path):
    map_dir = write_grid_net_map(tmp_path, "streets", blocks=12, block_m=100.0, resolution_m=0.5)  # 1.2 km
    grid = OccupancyGrid.load(map_dir)
    assert grid.tiled
    sc = scenario_from_dict({"planner": {"mode": "grid"}})
    # a street running east at x 0..1200; the first plan near its west end, the replan near its east end
    c = grid.width // 2 + 100
    rows = np.nonzero(np.asarray(grid.codes[0:grid.height, c:c + 1])[:, 0] == 1)[0]
    y = float(grid.cell_to_world(np.array([[rows[0] + 2, 0]]))[0, 1])
    first = np.array([[30.0, y], [180.0, y]])
    later = np.array([[950.0, y], [1100.0, y]])
    assert grid.lookup(np.vstack([first, later])).tolist() == [1, 1, 1, 1]
    node = make_node("guidance")
    window = GridMessage.from_grid(grid.around(first, REMOTE_PLAN_MARGIN_M))
    node.setup(codec.roundtrip(NodeSetup(scenario=scenario_to_dict(sc), grid=window)))
    bounds = window.to_grid().bounds_xy_m
    assert window_holds(bounds, first, 0.0) and not window_holds(bounds, later, REMOTE_REPLAN_INSET_M)
    req = PlanRequest(checkpoints_xy=later, start_heading_rad=0.0, end_heading_rad=0.0)
    with pytest.raises(CosimError, match="off the map"):
        node.step(5, req)
    node.call("replace_grid", codec.roundtrip(GridMessage.from_grid(grid.around(later, REMOTE_PLAN_MARGIN_M))))
    reply = node.step(5, req)
    assert reply.metrics["on_road"] and reply.metrics["distance_m"] == pytest.approx(150.0, abs=15.0)
