"""Default mode's polyline assembly and the finishing step both modes share, tested directly.

The assembly is pure given a ``segment_ok`` rule, so these use straight routes in
the open (every segment allowed) or with one segment forbidden by hand.
"""

from __future__ import annotations

import numpy as np

from cosim.guidance.polyline_assembly import PolylineInput, assemble_polyline
from cosim.guidance.result import PathSamples, PlanRequest, RouteTrace, finish_plan
from cosim.guidance.safety import SafetyLayers
from cosim.scenario import PlannerConfig, VehicleConfig
from cosim.world.grid import OccupancyGrid

EAST = np.array([1.0, 0.0])
#: checkpoint 0, a little off the route's first node (which is near it, on the lattice)
START = np.array([-0.5, 0.1])


def always_ok(p, q) -> bool:
    return True


def straight_route(x0: float, x1: float, step: float = 1.0) -> np.ndarray:
    xs = np.arange(x0, x1 + 1e-9, step)
    return np.column_stack([xs, np.zeros_like(xs)])


def polyline_input(route: np.ndarray, **kw) -> PolylineInput:
    args = dict(route_xy=route, intermediate_at={}, checkpoints_xy=np.array([START, route[-1]]),
                checkpoint_admissible=np.array([True, True]), start_xy=START, end_xy=route[-1],
                start_anchor_xy=None, start_dir=EAST, end_anchor_xy=None, end_dir=EAST, end_heading_held=True,
                spacing_m=1.0)
    args.update(kw)
    return PolylineInput(**args)


def test_without_leads_the_polyline_is_the_route_from_checkpoint_to_checkpoint():
    route = straight_route(0.0, 10.0)
    out = assemble_polyline(polyline_input(route), always_ok)
    np.testing.assert_array_equal(out.xy, np.vstack([START, route]))
    assert out.fixed == [0] and out.helpers == []
    end = np.array([10.4, -0.1])
    out = assemble_polyline(polyline_input(route, end_xy=end), always_ok)
    np.testing.assert_array_equal(out.xy, np.vstack([START, route, end]))


def test_leads_keep_their_anchors_and_a_tangent_point_along_each_heading():
    route = straight_route(2.0, 18.0)
    start, end = np.array([0.0, 0.0]), np.array([20.0, 0.0])
    inp = polyline_input(route, checkpoints_xy=np.array([start, end]), start_xy=start, end_xy=end,
                         start_anchor_xy=route[0], end_anchor_xy=route[-1])
    out = assemble_polyline(inp, always_ok)
    xy = out.xy
    # start checkpoint, lead-in anchor, half a node along the heading, route from the blend length on ...
    np.testing.assert_array_equal(xy[:3], [start, route[0], route[0] + 0.5 * EAST])
    assert xy[3][0] - route[0][0] >= inp.blend_m
    # ... route up to the blend length before the lead-out, half a node before its anchor, anchor, end
    np.testing.assert_array_equal(xy[-3:], [route[-1] - 0.5 * EAST, route[-1], end])
    assert route[-1][0] - xy[-4][0] >= inp.blend_m
    assert out.fixed == [0, 1, len(xy) - 2]
    assert out.helpers == [2, len(xy) - 3]


def test_intermediate_checkpoint_is_joined_smoothly_half_a_node_either_side():
    route = straight_route(0.0, 20.0)
    cp = np.array([10.0, 0.3])       # half a node off the lattice's line
    k = 10                           # the route index the first leg ended at
    inp = polyline_input(route, intermediate_at={k: 1}, checkpoints_xy=np.array([START, cp, route[-1]]),
                         checkpoint_admissible=np.array([True, True, True]))
    out = assemble_polyline(inp, always_ok)
    xy = out.xy
    i = int(np.flatnonzero((xy == cp).all(axis=1))[0])
    assert i in out.fixed and {i - 1, i + 1} <= set(out.helpers)
    np.testing.assert_allclose(np.hypot(*(xy[i + 1] - xy[i - 1])), 1.0)
    # the route nodes within the blend length of the checkpoint are left out
    near = np.hypot(*(route - cp).T) < inp.blend_m
    for p in route[near]:
        assert not (xy == p).all(axis=1).any()


def test_checkpoint_without_a_smooth_way_through_takes_its_node_place():
    route = straight_route(0.0, 20.0)
    cp = np.array([10.0, 0.3])
    inp = polyline_input(route, intermediate_at={10: 1}, checkpoints_xy=np.array([START, cp, route[-1]]),
                         checkpoint_admissible=np.array([True, True, True]))

    def no_tangent_join(p, q):   # the join's half-node points are on forbidden cells
        return not any(abs(abs(pt[0] - 10.0) - 0.5) < 1e-6 for pt in (p, q))

    out = assemble_polyline(inp, no_tangent_join)
    expected = np.vstack([START, route])
    expected[1 + 10] = cp
    np.testing.assert_array_equal(out.xy, expected)
    assert out.fixed == [0, 1 + 10] and out.helpers == []


def test_checkpoint_on_a_forbidden_cell_is_not_put_back():
    route = straight_route(0.0, 20.0)
    inp = polyline_input(route, intermediate_at={10: 1},
                         checkpoints_xy=np.array([START, [10.0, 0.3], route[-1]]),
                         checkpoint_admissible=np.array([True, False, True]))
    np.testing.assert_array_equal(assemble_polyline(inp, always_ok).xy, np.vstack([START, route]))


# ----------------------------------------------------------------------------- finish_plan
def _request(grid: OccupancyGrid, cps: np.ndarray) -> PlanRequest:
    return PlanRequest(grid=grid, checkpoints_xy=cps, start_heading_rad=0.0, end_heading_rad=0.0,
                       planner=PlannerConfig(), vehicle=VehicleConfig(), forbidden_distance_m=1.0, node_gap_cells=5)


def _samples(xy: np.ndarray, duration_s: float) -> PathSamples:
    s_m = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    n = len(xy)
    return PathSamples(xy=xy, heading=np.zeros(n), curvature=np.zeros(n), s_m=s_m, v_hat=np.ones(n),
                       predicted_duration_s=duration_s, mean_velocity_kmh=3.6 * s_m[-1] / duration_s,
                       checkpoints_kept=[0, 1], checkpoints_skipped=[])


def test_finish_plan_measures_the_path_and_flags_off_road_samples_per_mode():
    codes = np.zeros((50, 100), np.uint8)
    codes[20:30, :] = 1
    grid = OccupancyGrid(codes, 0.2, (0.0, 49 * 0.2), name="strip")
    admissible = codes != 0
    layers = SafetyLayers(admissible, 1.0, 2.0, road_distance_m=np.where(admissible, 5.0, 0.0))
    y_road = grid.cell_to_world(np.array([25.0, 0.0]))[1]
    xy = np.column_stack([np.linspace(1.0, 19.0, 91), np.full(91, y_road)])
    cps = xy[[0, -1]]
    trace = RouteTrace(xy[::10], np.zeros(10), np.zeros(10))
    r = finish_plan(_request(grid, cps), "default", _samples(xy, 6.0), layers, trace, [], {"k": 1})
    assert r.metrics.on_road and r.warnings == [] and r.mode == "default" and r.extras == {"k": 1}
    assert r.metrics.distance_m == r.path.s_m[-1]
    np.testing.assert_allclose(r.metrics.speed_kmh, 3.6 * 18.0 / 6.0)
    assert r.grid_spacing_m == 5 * 0.2
    np.testing.assert_array_equal(r.path.checkpoints_xy, cps)

    off = xy.copy()
    off[40:45, 1] = 0.5              # five samples off the road
    default = finish_plan(_request(grid, cps), "default", _samples(off, 6.0), layers, trace, [], {})
    seed = finish_plan(_request(grid, cps), "seed", _samples(off, 6.0), layers, trace, [], {})
    assert not default.metrics.on_road and not seed.metrics.on_road
    assert default.warnings[0].startswith("5 path samples lie on forbidden or off-road cells (first at (")
    assert seed.warnings[0].startswith("seed mode: 5 path samples")
