"""Default mode: safety layers, lead pieces, lattice A* over the legs, smoothing, predicted figures.

The stages, in order (README "Default mode" says why each departs from the seed):

1. safety layers and the straight lead-in/lead-out pieces that hold the requested headings;
2. the lattice, aligned with the lead-in anchor, and one planner node per checkpoint;
3. the search over the legs with the checkpoint rules (:mod:`.route_search`);
4. the polyline to smooth (:mod:`.polyline_assembly`), its lattice jogs simplified away;
5. smoothing (:mod:`.smoothing`), resampling, and the predicted speed profile;

and then the finishing step both modes share (:func:`.result.finish_plan`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cosim.guidance.lattice import Lattice, build_lattice, cells_admissible, segment_admissible
from cosim.guidance.metrics import duration_s, speed_profile, zone_speed_limits_mps
from cosim.guidance.polyline_assembly import PolylineInput, SegmentOk, assemble_polyline
from cosim.guidance.result import PathSamples, PlanningError, PlanRequest, PlanResult, RouteTrace, finish_plan
from cosim.guidance.route_search import LatticeRoute, search_route
from cosim.guidance.safety import safety_layers
from cosim.guidance.seed import road_mark_weights
from cosim.guidance.smoothing import sample_smoothed, simplify_polyline, smooth_polyline
from cosim.world.grid import OccupancyGrid


@dataclass(frozen=True)
class Leads:
    """The straight lead-in and lead-out pieces (world m): the route runs from anchor to anchor."""

    wanted_m: float
    start_dir: np.ndarray           # unit vector of the start heading
    end_dir: np.ndarray             # unit vector of the end heading
    start_anchor_xy: np.ndarray     # end of the lead-in (checkpoint 0 when it has no room)
    end_anchor_xy: np.ndarray       # start of the lead-out (the last checkpoint when it has no room)
    lead_in_m: float
    lead_out_m: float


@dataclass(frozen=True)
class SmoothedPath:
    """The smoothed path resampled at the sample spacing, with its heading and curvature."""

    xy: np.ndarray
    s_m: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    refits: int                     # clusters not fitted by the loosest spline


def plan_default(req: PlanRequest) -> PlanResult:
    """The default planner's plan through the request's checkpoints."""
    grid = req.grid
    warnings: list[str] = []
    t0 = time.perf_counter()
    layers = safety_layers(grid.codes, grid.resolution_m, req.planner.safe_distance_m, req.forbidden_distance_m)
    adm = layers.admissible
    segment_ok = _segment_ok(grid, adm)
    cps_admissible = _checkpoints_admissible(req, adm, warnings)
    leads = _lead_pieces(req, adm, warnings)
    t1 = time.perf_counter()
    lat = build_lattice(adm, layers.weight_at, lambda r, c: road_mark_weights(grid.codes[r, c]),
                        req.node_gap_cells, req.planner.headings,
                        offset=tuple(int(v) for v in grid.world_to_cell(leads.start_anchor_xy)))
    nodes = _checkpoint_nodes(req, lat, leads, segment_ok)
    t2 = time.perf_counter()
    route = search_route(req, lat, nodes, warnings)
    poly, fixed = _polyline_to_smooth(req, route, leads, cps_admissible, segment_ok)
    t3 = time.perf_counter()
    smoothed = _smooth(req, adm, poly, fixed, warnings)
    samples = _predicted_samples(req, smoothed, route)
    t4 = time.perf_counter()
    curvature = smoothed.curvature
    extras = {"headings": lat.headings, "lead_in_m": leads.lead_in_m, "lead_out_m": leads.lead_out_m,
              "refits": smoothed.refits,
              "timing_s": {"safety": t1 - t0, "lattice": t2 - t1, "search": t3 - t2, "smoothing": t4 - t3},
              "max_curvature_per_m": float(np.abs(curvature).max()) if len(curvature) else 0.0}
    return finish_plan(req, "default", samples, layers, RouteTrace(route.xy, route.cost, route.v_hat),
                       warnings, extras)


def _segment_ok(grid: OccupancyGrid, adm: np.ndarray) -> SegmentOk:
    """``ok(p, q)``: every cell the world segment p-q crosses is admissible."""
    def ok(p: np.ndarray, q: np.ndarray) -> bool:
        return segment_admissible(adm, grid.world_to_cell_float(p), grid.world_to_cell_float(q))
    return ok


# ----------------------------------------------------------------------------- stage 1: checkpoints, leads
def _checkpoints_admissible(req: PlanRequest, adm: np.ndarray, warnings: list[str]) -> np.ndarray:
    """Per checkpoint, whether it is on an admissible cell; a warning for each that is not."""
    cps = req.checkpoints_xy
    on_adm = cells_admissible(adm, req.grid.world_to_cell_float(cps))
    for i in np.nonzero(~on_adm)[0]:
        warnings.append(f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is closer than the forbidden "
                        f"distance {req.forbidden_distance_m:.2f} m to the road border; the path "
                        "starts/ends/passes there anyway")
    return on_adm


def _lead_pieces(req: PlanRequest, adm: np.ndarray, warnings: list[str]) -> Leads:
    """Straight lead-in and lead-out along the requested headings, shortened (warned) where the road is."""
    cps = req.checkpoints_xy
    lead_m = max(1.0, 1.5 * req.node_spacing_m)
    d_start = np.array([math.cos(req.start_heading_rad), math.sin(req.start_heading_rad)])
    d_end = np.array([math.cos(req.end_heading_rad), math.sin(req.end_heading_rad)])
    a0, lead_in = _lead_anchor(req.grid, adm, cps[0], d_start, lead_m)
    b0, lead_out = _lead_anchor(req.grid, adm, cps[-1], -d_end, lead_m)
    if lead_in < lead_m:
        warnings.append(f"start heading: only {lead_in:.2f} m of straight road ahead of checkpoint 0 "
                        f"(wanted {lead_m:.2f} m); the start heading error may exceed a few degrees")
    if lead_out < lead_m:
        warnings.append(f"end heading: only {lead_out:.2f} m of straight road before the last checkpoint "
                        f"(wanted {lead_m:.2f} m); the final heading error may exceed a few degrees")
    return Leads(lead_m, d_start, d_end, a0, b0, lead_in, lead_out)


def _lead_anchor(grid: OccupancyGrid, adm: np.ndarray, p: np.ndarray, direction: np.ndarray,
                 lead_m: float) -> tuple[np.ndarray, float]:
    """The farthest point up to ``lead_m`` along ``direction`` from ``p`` whose segment is admissible."""
    a_rc = grid.world_to_cell_float(p)
    length = lead_m
    while length > 0.2 * lead_m:
        q = p + direction * length
        if segment_admissible(adm, a_rc, grid.world_to_cell_float(q)):
            return q, length
        length *= 0.5
    return p.copy(), 0.0


# ----------------------------------------------------------------------------- stage 2: planner nodes
def _checkpoint_nodes(req: PlanRequest, lat: Lattice, leads: Leads, segment_ok: SegmentOk) -> list[int]:
    """One planner node per checkpoint (the lead anchors for the ends); a PlanningError naming one without."""
    grid, cps = req.grid, req.checkpoints_xy
    res = grid.resolution_m
    K = len(cps)
    forbidden = req.forbidden_distance_m
    radius = max(3.0 * req.node_gap_cells, (forbidden + 2 * req.node_spacing_m) / res)
    anchors = [leads.start_anchor_xy] + [cps[i] for i in range(1, K - 1)] + [leads.end_anchor_xy]
    nodes = []
    for i, p in enumerate(anchors):
        ahead = (leads.start_dir if (i == 0 and leads.lead_in_m > 0)
                 else (-leads.end_dir if (i == K - 1 and leads.lead_out_m > 0) else None))
        n = _snap_node(lat, grid, p, radius, ahead, segment_ok)
        if n is None:
            raise PlanningError(
                f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m: no admissible planner node within "
                f"{radius * res:.1f} m (the road there is narrower than twice the forbidden distance "
                f"{forbidden:.2f} m): move it towards the road centre, or lower planner.forbidden_distance_m "
                "or planner.position_margin_m")
        nodes.append(n)
    return nodes


def _snap_node(lat: Lattice, grid: OccupancyGrid, xy: np.ndarray, radius_cells: float,
               ahead: np.ndarray | None = None, reach_ok=None) -> int | None:
    """Nearest admissible planner node to a world point within ``radius_cells``, or None.

    With ``ahead`` (a world unit vector), nodes on that side of the point are preferred, so a
    route leaves a lead-in anchor forwards and reaches a lead-out anchor from behind.
    """
    rc = grid.world_to_cell_float(xy)
    g = lat.gap
    rc = rc - np.asarray(lat.offset, dtype=float)
    r_nodes = int(math.ceil(radius_cells / g)) + 1
    cr, cc = rc[0] / g, rc[1] / g
    r0, r1 = max(0, int(math.floor(cr)) - r_nodes), min(lat.rows - 1, int(math.ceil(cr)) + r_nodes)
    c0, c1 = max(0, int(math.floor(cc)) - r_nodes), min(lat.cols - 1, int(math.ceil(cc)) + r_nodes)
    if r0 > r1 or c0 > c1:
        return None
    rr, ccs = np.mgrid[r0:r1 + 1, c0:c1 + 1]
    d = np.hypot(rr * g - rc[0], ccs * g - rc[1])
    ok = lat.node_admissible[r0:r1 + 1, c0:c1 + 1] & (d <= radius_cells)
    if not ok.any():
        return None
    if ahead is not None:
        # world (x, y) offsets of the nodes from the point: +col -> +x, +row -> -y
        side = (ccs * g - rc[1]) * ahead[0] - (rr * g - rc[0]) * ahead[1]
        if (ok & (side >= -1e-9)).any():
            ok = ok & (side >= -1e-9)
    d = np.where(ok, d, np.inf).ravel()
    order = np.argsort(d, kind="stable")  # ties: first in row-major order (deterministic)
    nodes = rr.ravel() * lat.cols + ccs.ravel()
    if reach_ok is not None:
        # prefer a node joined to the point by a straight admissible segment
        for k in order[:16]:
            if not np.isfinite(d[k]):
                break
            if reach_ok(grid.cell_to_world(lat.node_cell(nodes[k]).astype(float)), xy):
                return int(nodes[k])
    return int(nodes[order[0]])


# ----------------------------------------------------------------------------- stage 4: the polyline
def _polyline_to_smooth(req: PlanRequest, route: LatticeRoute, leads: Leads, cps_admissible: np.ndarray,
                        segment_ok: SegmentOk) -> tuple[np.ndarray, list[int]]:
    """The assembled polyline with its lattice jogs simplified away, and the vertices the path must pass."""
    cps = req.checkpoints_xy
    spacing_m = req.node_spacing_m
    ended_at_goal = route.kept[-1] == len(cps) - 1
    assembled = assemble_polyline(PolylineInput(
        route_xy=route.xy, intermediate_at=route.intermediate_at, checkpoints_xy=cps,
        checkpoint_admissible=cps_admissible, start_xy=cps[0],
        end_xy=cps[-1] if ended_at_goal else cps[route.kept[-1]],
        start_anchor_xy=leads.start_anchor_xy if leads.lead_in_m > 0 else None, start_dir=leads.start_dir,
        end_anchor_xy=leads.end_anchor_xy if (leads.lead_out_m > 0 and ended_at_goal) else None,
        end_dir=leads.end_dir, end_heading_held=route.end_heading_held and ended_at_goal,
        spacing_m=spacing_m), segment_ok)
    poly, remap = simplify_polyline(assembled.xy, set(assembled.fixed) | set(assembled.helpers),
                                    min(0.25, 0.3 * spacing_m), segment_ok)
    return poly, [remap[i] for i in assembled.fixed]


# ----------------------------------------------------------------------------- stage 5: smoothing, speeds
def _smooth(req: PlanRequest, adm: np.ndarray, poly: np.ndarray, fixed: list[int],
            warnings: list[str]) -> SmoothedPath:
    """Splines through the polyline (within the turning radius where the road allows), resampled."""
    grid, vehicle = req.grid, req.vehicle

    def admissible_of(xy: np.ndarray) -> np.ndarray:
        return cells_admissible(adm, grid.world_to_cell_float(xy))

    max_curvature = math.tan(vehicle.max_steer_rad) / vehicle.wheelbase_m
    dense, refits, too_curved = smooth_polyline(poly, admissible_of, req.planner.aware_distance_m, tuple(fixed),
                                                max_curvature)
    xy, s_m, heading, curvature, warning = sample_smoothed(dense, req.planner.sample_spacing_m, too_curved,
                                                           1 / max_curvature,
                                                           "(the road leaves no room for a wider one)")
    if warning:
        warnings.append(warning)
    return SmoothedPath(xy, s_m, heading, curvature, refits)


def _predicted_samples(req: PlanRequest, path: SmoothedPath, route: LatticeRoute) -> PathSamples:
    """The predicted speed profile along the path (map maximum, curves, zones, stops) and its figures."""
    grid, vehicle = req.grid, req.vehicle
    xy, s_m = path.xy, path.s_m
    v_max = vehicle.max_speed_mps
    v, n_stops = speed_profile(s_m, path.curvature, grid.lookup(xy), v_max, vehicle.max_accel_mps2,
                               zone_speed_limits_mps(grid, xy))
    dur = duration_s(s_m, v, n_stops)
    return PathSamples(xy=xy, heading=path.heading, curvature=path.curvature, s_m=s_m, v_hat=v / v_max,
                       predicted_duration_s=dur, mean_velocity_kmh=3.6 * s_m[-1] / dur if dur > 0 else 0.0,
                       checkpoints_kept=route.kept, checkpoints_skipped=route.skipped)
