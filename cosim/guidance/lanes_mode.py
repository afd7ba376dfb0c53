"""Lanes mode: the reference path along the route's lane centre lines, smoothed within the lane.

The stages, in order:

1. the lane route (:mod:`.lane_route`): checkpoints snapped to car lanes,
   sumolib's router between them, the lanes and junction connections taken;
2. where the path may run (:mod:`.lane_corridor`): admissible road near the
   route, within a corridor of the lane centre line;
3. smoothing with the grid mode's clamped B-splines (:mod:`.smoothing`): a fit
   admissible only within the lane corridor (half the lane width less half the
   car's, at least :data:`LANE_CORRIDOR_M`) and within the car's minimum
   turning radius; where a lane curve is tighter than the car can turn, the
   fit may use the larger shares :data:`WIDE_CORRIDOR_SHARES` of the lane width;
4. the predicted speed profile, with the lanes' speed limits from the net;

and then :func:`.result.finish_plan` as in the other modes (every sample
checked on admissible road).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.spatial import cKDTree

from cosim.guidance.lane_corridor import lane_corridor
from cosim.guidance.lane_route import LaneGraph, LaneRouteError
from cosim.guidance.metrics import duration_s, speed_profile, zone_speed_limits_mps
from cosim.guidance.result import PathSamples, PlanningError, PlanRequest, PlanResult, RouteTrace, finish_plan
from cosim.guidance.smoothing import sample_smoothed, simplify_polyline, smooth_polyline
from cosim.world.lane_network import LaneNetwork
from cosim.world.polyline import arc_length

#: the smoothed path stays within this of the lane centre line at least (m)
LANE_CORRIDOR_M = 0.35
#: where the lane curves tighter than the car turns, the fit may stray these shares of the lane width,
#: tried in order (a sharp drawn corner needs most of the lane for the car's radius)
WIDE_CORRIDOR_SHARES = (0.45, 0.75)
#: change points farther apart than this are fitted apart (m): lane polylines bend gently between
#: their vertices, so clusters stay short and a tight corner does not refit a whole curvy street
LANE_AWARE_DISTANCE_M = 4.0
#: spline evaluation step while trying fits (m): the grid's cell, the accepted fit is checked at the sample spacing
TRIAL_STEP_M = 0.2
#: a cluster no fit of the ladder keeps within the car's radius tries its polygon with even legs of these (m):
#: a junction's internal lane is a curve of short legs between long straight ones (see smoothing._subdivide)
EVEN_LEGS_M = (3.0, 2.0)
#: the samples' nearest centre-line point is looked for within this first (m)
NEAREST_BOUND_M = 1.0
#: every this many samples one asks for its this many nearest centre-line points (:func:`_nearest_lane`)
NEAREST_STRIDE = 13
NEAREST_K = 16
#: the lane polyline's vertices closer than this to a straight line are dropped before smoothing (m)
SIMPLIFY_TOLERANCE_M = 0.05

_GRAPHS: dict[tuple[int, float], tuple[LaneNetwork, LaneGraph]] = {}


def lane_graph(lanes: LaneNetwork, min_turn_radius_m: float) -> LaneGraph:
    """The planning graph of a lane network for a car, built once and kept (one network at a time)."""
    key = (id(lanes), round(float(min_turn_radius_m), 6))
    hit = _GRAPHS.get(key)
    if hit is None or hit[0] is not lanes:
        _GRAPHS.clear()
        hit = _GRAPHS[key] = (lanes, LaneGraph(lanes, min_turn_radius_m))
    return hit[1]


def _off_road_note(req: PlanRequest, checkpoint: int | None) -> str:
    """' (it is off the road on map X)' when the checkpoint the error names lies on an off-road cell."""
    if checkpoint is None:
        return ""
    p = req.checkpoints_xy[checkpoint:checkpoint + 1]
    if req.grid.contains(p)[0] and req.grid.lookup(p)[0] != 0:
        return ""
    return f" (it is off the road on map {req.grid.name!r}: `cosim show` draws the map)"


def _nearest_lane(points: np.ndarray, point_lane: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """The lane of the nearest of ``points`` per query (``point_lane[nearest]``), as one query per point would give.

    The queries are a path along the points. Every :data:`NEAREST_STRIDE`-th query (a centre) asks for its
    :data:`NEAREST_K` nearest points. When they are all of one lane, every query of the centre's stretch
    closer to it than half the gap between its nearest and its K-th nearest point has its nearest point
    among those K (any other point is farther than the K-th less that distance), so that lane. The others
    (near a lane's end, where the lanes meet) are asked one by one, the search bounded to
    :data:`NEAREST_BOUND_M` first (most samples lie within a metre of the centre line).
    """
    tree = cKDTree(points, leafsize=32, balanced_tree=False)
    n = len(queries)
    out = np.empty(n, point_lane.dtype)
    rest = np.arange(n)
    centres = np.arange(NEAREST_STRIDE // 2, n, NEAREST_STRIDE)
    if len(centres):
        dist_k, idx_k = tree.query(queries[centres], k=NEAREST_K, distance_upper_bound=NEAREST_BOUND_M)
        lane_k = point_lane[np.minimum(idx_k, len(points) - 1)]   # (a missing neighbour: inf, index len(points))
        one_lane = (lane_k == lane_k[:, :1]).all(axis=1) & np.isfinite(dist_k[:, -1])
        with np.errstate(invalid="ignore"):
            reach = 0.5 * (dist_k[:, -1] - dist_k[:, 0]) - 1e-9   # (less a margin for rounding)
        centre_of = np.minimum(rest // NEAREST_STRIDE, len(centres) - 1)
        off = queries - queries[centres[centre_of]]
        sure = one_lane[centre_of] & (np.hypot(off[:, 0], off[:, 1]) < reach[centre_of])
        out[sure] = lane_k[centre_of[sure], 0]
        rest = np.flatnonzero(~sure)
    if len(rest):
        dist, idx = tree.query(queries[rest], distance_upper_bound=NEAREST_BOUND_M)
        far = ~np.isfinite(dist)
        if far.any():
            idx[far] = tree.query(queries[rest[far]])[1]
        out[rest] = point_lane[idx]
    return out


def min_turn_radius_m(vehicle) -> float:
    """The car's minimum turning radius of the rear axle: L / tan(max steer)."""
    return vehicle.wheelbase_m / math.tan(vehicle.max_steer_rad)


def plan_lanes(req: PlanRequest, lanes: LaneNetwork, blocked_lane_ids: tuple[str, ...] = ()) -> PlanResult:
    """The lanes mode's plan through the request's checkpoints (the start leaving ``blocked_lane_ids``)."""
    t0 = time.perf_counter()
    radius = min_turn_radius_m(req.vehicle)
    graph = lane_graph(lanes, radius)
    try:
        route = graph.route(req.checkpoints_xy, req.start_heading_rad, req.end_heading_rad,
                            blocked_lane_ids)
    except LaneRouteError as e:
        raise PlanningError(str(e) + _off_road_note(req, e.checkpoint)) from None
    warnings = list(route.warnings)
    t1 = time.perf_counter()
    grid, vehicle = req.grid, req.vehicle
    raw = route.xy
    s_raw = arc_length(raw)
    step = 0.5 * grid.resolution_m
    dense_s = np.unique(np.concatenate([np.arange(0.0, s_raw[-1], step), s_raw]))
    dense = np.column_stack([np.interp(dense_s, s_raw, raw[:, 0]), np.interp(dense_s, s_raw, raw[:, 1])])
    dense_lane = route.lane_of_point[np.clip(np.searchsorted(s_raw, dense_s, side="right") - 1, 0, len(raw) - 1)]
    widths = lanes.lane_width_m[dense_lane]
    tight = np.maximum(LANE_CORRIDOR_M, 0.5 * (widths - vehicle.width_m))
    corridors = [tight] + [np.maximum(tight, share * widths) for share in WIDE_CORRIDOR_SHARES]
    corridor = lane_corridor(grid, dense, corridors, req.forbidden_distance_m)
    t2 = time.perf_counter()
    poly, _ = simplify_polyline(raw, set(), SIMPLIFY_TOLERANCE_M, lambda p, q: True)
    # in the lane first; the wider corridor only for a curve too tight for the car
    smoothed, _, too_curved = smooth_polyline(poly, [corridor.admissible_of(k) for k in range(len(corridors))],
                                              min(req.planner.aware_distance_m, LANE_AWARE_DISTANCE_M), (),
                                              1.0 / radius,
                                              dense_step_m=req.planner.sample_spacing_m,
                                              trial_step_m=TRIAL_STEP_M, least_curved=True,
                                              even_legs_m=EVEN_LEGS_M)
    xy, s_m, heading, curvature, warning = sample_smoothed(smoothed, req.planner.sample_spacing_m, too_curved,
                                                           radius, "where the lanes leave no room for a wider one")
    if warning:
        warnings.append(warning)
    lane_of_sample = _nearest_lane(dense, dense_lane, xy)
    v_max = vehicle.max_speed_mps
    lane_speed = lanes.lane_speed_mps[lane_of_sample]
    zone = zone_speed_limits_mps(grid, xy)
    limits = lane_speed if zone is None else np.minimum(lane_speed, zone)
    v, n_stops = speed_profile(s_m, curvature, grid.lookup(xy), v_max, vehicle.max_accel_mps2, limits)
    dur = duration_s(s_m, v, n_stops)
    t3 = time.perf_counter()
    snapped = req.checkpoints_xy.copy()
    for k, snap in zip(route.kept, route.snaps):
        snapped[k] = snap.xy
    samples = PathSamples(xy=xy, heading=heading, curvature=curvature, s_m=s_m, v_hat=v / v_max,
                          predicted_duration_s=dur, mean_velocity_kmh=3.6 * s_m[-1] / dur if dur > 0 else 0.0,
                          checkpoints_kept=route.kept, checkpoints_skipped=route.skipped, speed_limit_mps=lane_speed)
    extras = {"edges": route.edges, "lanes": route.lanes, "lane_changes": route.lane_changes,
              "snap_distance_m": [s.distance_m for s in route.snaps], "lane_speed_mps": lane_speed,
              "lane_of_sample": lane_of_sample,
              "max_curvature_per_m": float(np.abs(curvature).max()) if len(curvature) else 0.0,
              "timing_s": {"route": t1 - t0, "corridor": t2 - t1, "smoothing": t3 - t2}}
    trace = RouteTrace(raw, s_raw, np.minimum(lanes.lane_speed_mps[route.lane_of_point], v_max) / v_max)
    return finish_plan(dataclasses.replace(req, checkpoints_xy=snapped), "lanes", samples, None, trace,
                       warnings, extras, on_road_of=corridor.on_road)
