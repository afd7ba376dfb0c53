"""plan_route: checkpoints in, smoothed reference path and predicted figures out.

Two modes (``planner.mode``):

* ``default`` — distance-transform safety layers, A* over (node, heading)
  with 8 or 16 headings and the seed's simulated velocities, per-edge
  collision checks, clamped cubic B-splines checked against the map, exact
  start/end headings through straight lead-in/lead-out pieces.
* ``seed`` — the seed's exact rules (safety matrix, cell-only Dijkstra with its
  heap, quadratic rational B-spline, 0.05 m resampling); see :mod:`.seed`.

Forbidden distance: the path is the rear-axle centre, so a point of the path
must keep the car's sides on the road: half the body width plus a margin for
the position error (``planner.position_margin_m``). The front overhang
follows the path ahead of the axle and so sweeps cells the path itself has
just been checked on (cutting a corner by at most a fraction of the overhang
in the tightest turns, which the margin absorbs); a full footprint disk
(centre-to-corner, about 2.9 m) would close most of our 6-7 m roads. In seed
mode the unset default is the seed's own 1.0 m.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError
from cosim.guidance.core import (LOSS_DISTANCE, LOSS_VELOCITY, LatticeWorkspace, lattice_backtrack,
                                 run_lattice_search)
from cosim.guidance.lattice import Lattice, build_lattice, cells_admissible, segment_admissible
from cosim.guidance.metrics import (PlanMetrics, duration_s, orientation_errors_deg, speed_profile)
from cosim.guidance.safety import SafetyLayers, layers_from_safe, safety_layers, seed_safety_matrix
from cosim.guidance.seed import grid_gap_px, road_mark_weights, seed_plan, seed_smooth, seed_speed_profile
from cosim.guidance.smoothing import heading_and_curvature, resample, simplify_polyline, smooth_polyline
from cosim.scenario import PlannerConfig, VehicleConfig
from cosim.world.grid import OccupancyGrid
from cosim.world.state import ReferencePath, wrap_angle

#: route nodes this close to a lead anchor or checkpoint are left out of the polyline (m)
BLEND_LENGTH_M = 3.0
#: per heading count: a turn wider than this (rad) must be followed by a narrower one, so turns are a
#: node apart (8 headings: 45 deg turns; 16: every turn) and the route's corners can be rounded within
#: the car's turning radius; dropped for a leg that needs sharper turns (with a warning)
WIDE_TURN_RAD = {8: 0.6, 16: 0.3}
#: the seed's forbidden distance, the seed-mode default (m)
SEED_FORBIDDEN_DISTANCE_M = 1.0


class PlanningError(CosimError):
    """No plan: a checkpoint off the grid or the road, or an unreachable first leg."""


@dataclass
class PlanResult:
    """A plan: the reference path, its predicted figures, what was skipped and why, and plot data."""

    path: ReferencePath
    metrics: PlanMetrics
    warnings: list[str]
    checkpoints_skipped: list[int]
    #: the search's route (planner nodes, world m) with its cumulative cost and simulated velocity
    route_xy: np.ndarray
    route_cost: np.ndarray
    route_v_hat: np.ndarray
    safety: SafetyLayers
    mode: str = "default"
    grid_spacing_m: float = 0.0
    extras: dict = field(default_factory=dict)


def forbidden_distance_m(planner: PlannerConfig, vehicle: VehicleConfig) -> float:
    """The forbidden distance in use: the scenario's, else half-width + margin (seed mode: 1.0 m)."""
    if planner.forbidden_distance_m is not None:
        return float(planner.forbidden_distance_m)
    if planner.mode == "seed":
        return SEED_FORBIDDEN_DISTANCE_M
    return vehicle.width_m / 2.0 + planner.position_margin_m


def grid_gap_cells(grid: OccupancyGrid, planner: PlannerConfig) -> int:
    """Planner node spacing in cells: the scenario's grid_spacing_m, else the seed's floor(1 m / resolution)."""
    if planner.grid_spacing_m is None or planner.mode == "seed":
        return grid_gap_px(grid.resolution_m)
    return max(1, int(round(planner.grid_spacing_m / grid.resolution_m)))


def zone_speed_limits_mps(grid: OccupancyGrid, xy: np.ndarray) -> np.ndarray | None:
    """Per sample, the speed limit of the speed-limit zone it is in (m/s, inf outside), from the grid's zones."""
    limits = {z.index: z.speed_limit_kmh / 3.6 for z in grid.zones
              if z.code == 7 and z.speed_limit_kmh is not None}
    if not limits or grid.zone_index is None:
        return None
    idx = grid.zone_at(xy)
    out = np.full(len(xy), np.inf)
    for k, v in limits.items():
        out[idx == k] = v
    return out


def _check_checkpoints(grid: OccupancyGrid, checkpoints_xy: np.ndarray) -> np.ndarray:
    cps = np.asarray(checkpoints_xy, dtype=float)
    if cps.ndim != 2 or cps.shape[1] != 2 or len(cps) < 2:
        raise PlanningError(f"route.checkpoints: need at least two [x, y] points in metres, got shape {cps.shape}")
    if not np.isfinite(cps).all():
        raise PlanningError("route.checkpoints: every coordinate must be a finite number")
    inside = grid.contains(cps)
    codes = grid.lookup(cps)
    x0, y0, x1, y1 = grid.bounds_xy_m
    for i, (p, ok, code) in enumerate(zip(cps, inside, codes)):
        if not ok:
            raise PlanningError(
                f"checkpoint {i} at ({p[0]:.2f}, {p[1]:.2f}) m is off the map {grid.name!r} "
                f"(x {x0:.1f}..{x1:.1f}, y {y0:.1f}..{y1:.1f} m): move it onto the map in route.checkpoints")
        if code == 0:
            raise PlanningError(
                f"checkpoint {i} at ({p[0]:.2f}, {p[1]:.2f}) m is off the road on map {grid.name!r}: "
                "move it onto a road in route.checkpoints (`cosim show` draws the map)")
    return cps


def plan_route(grid: OccupancyGrid, checkpoints_xy: np.ndarray, start_heading_rad: float, end_heading_rad: float,
               planner: PlannerConfig, vehicle: VehicleConfig) -> PlanResult:
    """Plan, smooth and measure a route through ``checkpoints_xy`` (world m, start first)."""
    t0 = time.perf_counter()
    cps = _check_checkpoints(grid, checkpoints_xy)
    if planner.mode == "seed":
        result = _plan_seed(grid, cps, start_heading_rad, end_heading_rad, planner, vehicle)
    else:
        result = _plan_default(grid, cps, start_heading_rad, end_heading_rad, planner, vehicle)
    result.metrics.plan_time_s = time.perf_counter() - t0
    return result


# ============================================================================ default mode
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


def _plan_default(grid, cps, start_heading, end_heading, planner, vehicle) -> PlanResult:
    res = grid.resolution_m
    forbidden = forbidden_distance_m(planner, vehicle)
    t0 = time.perf_counter()
    layers = safety_layers(grid.codes, res, planner.safe_distance_m, forbidden)
    adm = layers.admissible
    gap = grid_gap_cells(grid, planner)
    spacing_m = gap * res
    warnings: list[str] = []
    skipped: list[int] = []
    K = len(cps)

    on_adm = cells_admissible(adm, grid.world_to_cell_float(cps))
    for i in np.nonzero(~on_adm)[0]:
        warnings.append(f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is closer than the forbidden "
                        f"distance {forbidden:.2f} m to the road border; the path starts/ends/passes there anyway")

    # straight lead-in and lead-out hold the requested headings exactly
    lead_m = max(1.0, 1.5 * spacing_m)
    d_start = np.array([math.cos(start_heading), math.sin(start_heading)])
    d_end = np.array([math.cos(end_heading), math.sin(end_heading)])
    a0, lead_in = _lead_anchor(grid, adm, cps[0], d_start, lead_m)
    b0, lead_out = _lead_anchor(grid, adm, cps[-1], -d_end, lead_m)
    if lead_in < lead_m:
        warnings.append(f"start heading: only {lead_in:.2f} m of straight road ahead of checkpoint 0 "
                        f"(wanted {lead_m:.2f} m); the start heading error may exceed a few degrees")
    if lead_out < lead_m:
        warnings.append(f"end heading: only {lead_out:.2f} m of straight road before the last checkpoint "
                        f"(wanted {lead_m:.2f} m); the final heading error may exceed a few degrees")

    # align the lattice with the start anchor, so a straight start is on nodes
    t1 = time.perf_counter()
    lat = build_lattice(adm, layers.weight_at, lambda r, c: road_mark_weights(grid.codes[r, c]), gap,
                        planner.headings,
                        offset=tuple(int(v) for v in grid.world_to_cell(a0)))
    H = lat.headings
    radius = max(3.0 * gap, (forbidden + 2 * spacing_m) / res)
    anchors = [a0] + [cps[i] for i in range(1, K - 1)] + [b0]

    def reach_ok(p, q):
        return segment_admissible(adm, grid.world_to_cell_float(p), grid.world_to_cell_float(q))

    nodes = []
    for i, p in enumerate(anchors):
        ahead = d_start if (i == 0 and lead_in > 0) else (-d_end if (i == K - 1 and lead_out > 0) else None)
        n = _snap_node(lat, grid, p, radius, ahead, reach_ok)
        if n is None:
            raise PlanningError(
                f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m: no admissible planner node within "
                f"{radius * res:.1f} m (the road there is narrower than twice the forbidden distance "
                f"{forbidden:.2f} m): move it towards the road centre, or lower planner.forbidden_distance_m "
                "or planner.position_margin_m")
        nodes.append(n)

    loss = LOSS_VELOCITY if planner.loss == "velocity" else LOSS_DISTANCE
    gain = spacing_m / 10.0
    h_start = lat.nearest_heading(start_heading)
    h_end = lat.nearest_heading(end_heading)
    state = (h_start, 0.0, 0.0, 0.0, False)   # heading, v, omega, cost, free start
    route_states = [np.array([(nodes[0] * H + h_start) * 2])]
    route_fields = [(np.zeros(1), np.zeros(1))]  # (v_hat, cost) per route state
    kept = [0]
    cur = 0
    i = 1
    end_held = True
    t2 = time.perf_counter()
    while i < K:
        last = i == K - 1
        tgt_heading = h_end if last else -1
        found = _search_leg(lat, nodes[cur], state, nodes[i], tgt_heading, loss, gain)
        if found is None and cur == 0 and not state[4]:
            # no room to leave exactly along the start heading: let the first move turn by up to 45 deg
            # (the path itself still starts along the requested heading)
            found = _search_leg(lat, nodes[cur], state[:4] + (True,), nodes[i], tgt_heading, loss, gain)
            if found is not None:
                warnings.append("start: no room for a first move along the start heading; the route turns by up "
                                "to 45 deg right after the start")
        if found is not None and found[4]:
            end_held = False
            warnings.append(f"last checkpoint {i}: no approach along the end heading "
                            f"{math.degrees(wrap_angle(end_heading)):.1f} deg; arriving from another direction")
        if found is None:
            if cur == 0 and last:
                # the first leg: no checkpoint at all can be reached from the start
                raise PlanningError(
                    f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m"
                    f"{' (and every checkpoint before it)' if i > 1 else ''} cannot be reached from checkpoint 0 at "
                    f"({cps[0][0]:.2f}, {cps[0][1]:.2f}) m leaving along the start heading "
                    f"{math.degrees(wrap_angle(start_heading)):.1f} deg: check that a road joins them, the start heading, "
                    "and that the road is wider than twice the forbidden distance "
                    f"{forbidden:.2f} m (planner.forbidden_distance_m)")
            skipped.append(i)
            if last:
                warnings.append(f"last checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is unreachable; "
                                f"the route ends at checkpoint {kept[-1]}")
                break
            warnings.append(f"checkpoint {i} at ({cps[i][0]:.2f}, {cps[i][1]:.2f}) m is unreachable; skipped")
            i += 1
            continue
        states, v_leg, cost_leg, final, _, relaxed = found
        if relaxed:
            warnings.append(f"leg to checkpoint {i}: needs turns sharper than 45 deg per "
                            f"{spacing_m:.2f} m; the path may bend tighter than the car can")
        route_states.append(states)
        route_fields.append((v_leg, cost_leg))
        state = final
        kept.append(i)
        cur = i
        i += 1

    all_states = np.concatenate(route_states)
    route_nodes = all_states // (2 * H)
    route_cells = lat.node_cell(route_nodes)
    route_xy = grid.cell_to_world(route_cells.astype(float))
    route_v = np.concatenate([f[0] for f in route_fields])
    route_cost = np.concatenate([f[1] for f in route_fields])

    # --- the polyline to smooth: checkpoints back in, straight leads at both ends
    ended_at_goal = kept[-1] == K - 1
    leg_bounds = np.cumsum([1] + [len(s) for s in route_states[1:]])  # index in route of each kept checkpoint
    inter = {int(leg_bounds[j]) - 1: kept[j] for j in range(1, len(kept) - 1)}
    end_cp = cps[-1] if ended_at_goal else cps[kept[-1]]
    poly, fixed, helpers = _assemble_polyline(grid, adm, cps[0], end_cp, route_xy, inter, cps, on_adm,
                                     a0 if lead_in > 0 else None, d_start,
                                     b0 if (lead_out > 0 and ended_at_goal) else None, d_end,
                                     end_held and ended_at_goal, spacing_m)

    def admissible_of(xy):
        return cells_admissible(adm, grid.world_to_cell_float(xy))

    def seg_ok(p, q):
        return segment_admissible(adm, grid.world_to_cell_float(p), grid.world_to_cell_float(q))

    poly, remap = simplify_polyline(poly, set(fixed) | set(helpers), min(0.25, 0.3 * spacing_m), seg_ok)
    fixed = [remap[i] for i in fixed]
    max_curvature = math.tan(vehicle.max_steer_rad) / vehicle.wheelbase_m
    t3 = time.perf_counter()
    dense, refits, too_curved = smooth_polyline(poly, admissible_of, planner.aware_distance_m, tuple(fixed),
                                                max_curvature)
    xy, s_m = resample(dense, planner.sample_spacing_m)
    heading, curvature = heading_and_curvature(xy, s_m)
    on_samples = admissible_of(xy)
    # every sample is judged, the checkpoints included (one in the forbidden band was warned about above)
    on_road = bool(on_samples.all())
    if too_curved:
        warnings.append(f"smoothing: {too_curved} curve(s) tighter than the car's minimum turning radius "
                        f"{1 / max_curvature:.2f} m (the road leaves no room for a wider one); max curvature "
                        f"{np.abs(curvature).max():.2f} 1/m")
    if not on_road:
        bad = xy[~on_samples]
        warnings.append(f"{len(bad)} path samples lie on forbidden or off-road cells "
                        f"(first at ({bad[0][0]:.2f}, {bad[0][1]:.2f}) m)")
    v_max = vehicle.max_speed_mps
    v, n_stops = speed_profile(s_m, curvature, grid.lookup(xy), v_max, vehicle.max_accel_mps2,
                               zone_speed_limits_mps(grid, xy))
    t4 = time.perf_counter()
    path = ReferencePath(xy=xy, heading=heading, curvature=curvature, s_m=s_m, v_hat=v / v_max,
                         checkpoints_xy=cps[kept], sample_spacing_m=planner.sample_spacing_m)
    e0, e1 = orientation_errors_deg(xy, s_m, start_heading, end_heading)
    dur = duration_s(s_m, v, n_stops)
    metrics = PlanMetrics(
        distance_m=float(s_m[-1]), predicted_duration_s=dur,
        mean_velocity_kmh=3.6 * s_m[-1] / dur if dur > 0 else 0.0,
        speed_kmh=3.6 * float(np.hypot(*(xy[-1] - xy[0]))) / dur if dur > 0 else 0.0,
        initial_orientation_error_deg=e0, final_orientation_error_deg=e1, plan_time_s=0.0,
        n_samples=len(xy), sample_spacing_m=planner.sample_spacing_m, checkpoints_skipped=sorted(skipped),
        on_road=on_road)
    return PlanResult(path=path, metrics=metrics, warnings=warnings, checkpoints_skipped=sorted(skipped),
                      route_xy=route_xy, route_cost=route_cost, route_v_hat=route_v, safety=layers,
                      mode="default", grid_spacing_m=spacing_m,
                      extras={"headings": H, "lead_in_m": lead_in, "lead_out_m": lead_out, "refits": refits,
                              "timing_s": {"safety": t1 - t0, "lattice": t2 - t1, "search": t3 - t2,
                                           "smoothing": t4 - t3},
                              "max_curvature_per_m": float(np.abs(curvature).max()) if len(curvature) else 0.0})


def _assemble_polyline(grid, adm, start_cp, end_cp, route_xy, inter, cps, on_adm, a0, d_start, b0, d_end,
                       end_held, spacing_m):
    """The polyline to smooth, admissible segment by segment wherever the map allows.

    [start checkpoint, lead-in anchor, (a point along the start heading), route nodes (intermediate
    checkpoints put back in), (a point along the end heading), lead-out anchor, end checkpoint].
    Route nodes closer than a blend length to an anchor or checkpoint are left out, so the
    path moves sideways onto the lattice's line gently (they are up to half a node off it).
    Returns (points, indices of vertices the smoothed path must pass through, indices of the
    vertices that set the tangents there, which simplification keeps too).
    """
    def seg_ok(p, q):
        return segment_admissible(adm, grid.world_to_cell_float(p), grid.world_to_cell_float(q))

    n = len(route_xy)
    half = 0.5 * spacing_m
    blend = max(BLEND_LENGTH_M, 2.5 * spacing_m)
    poly = [start_cp]
    fixed = [0]
    helpers: list[int] = []
    k0 = 0
    if a0 is not None:
        poly.append(a0)
        fixed.append(1)
        lead_pt = a0 + half * d_start
        k = None
        for reach in (blend, 1.5 * half):
            ks = [k for k in range(1, n) if np.dot(route_xy[k] - a0, d_start) >= reach]
            k = next((k for k in ks[:4] if seg_ok(a0, lead_pt) and seg_ok(lead_pt, route_xy[k])), None)
            if k is not None:
                break
        if k is not None:
            poly.append(lead_pt)
            helpers.append(len(poly) - 1)
            k0 = k
        else:
            k0 = next((k for k in range(min(n - 1, 6), -1, -1) if seg_ok(a0, route_xy[k])), 0)
    k1 = n - 1
    tail: list[np.ndarray] = []
    tail_fixed: list[int] = []
    if b0 is not None and end_held:
        lead_pt = b0 - half * d_end
        k = None
        for reach in (blend, 1.5 * half):
            ks = [k for k in range(n - 2, k0 - 1, -1) if np.dot(b0 - route_xy[k], d_end) >= reach]
            k = next((k for k in ks[:4] if seg_ok(route_xy[k], lead_pt) and seg_ok(lead_pt, b0)), None)
            if k is not None:
                break
        if k is not None:
            k1 = k
            tail = [lead_pt, b0]
        else:
            k1 = next((k for k in range(max(k0, n - 7), n) if seg_ok(route_xy[k], b0)), n - 1)
            tail = [b0]
        tail_fixed = [len(tail) - 1]
    elif b0 is not None:
        tail = [b0] if seg_ok(route_xy[-1], b0) else []
        tail_fixed = [len(tail) - 1] if tail else []
    # intermediate checkpoints: the route nodes within the blend length around each are left out
    windows: dict[int, tuple[int, int, int]] = {}   # first index of the window -> (checkpoint row, k, last)
    taken = -1
    for k in sorted(inter):
        j = inter[k]
        if not (on_adm[j] and k0 < k < k1):
            continue
        lo = hi = k
        while lo - 1 > max(k0, taken) and np.hypot(*(route_xy[lo - 1] - cps[j])) < blend:
            lo -= 1
        while hi + 1 < k1 and np.hypot(*(route_xy[hi + 1] - cps[j])) < blend:
            hi += 1
        windows[lo] = (j, k, hi)
        taken = hi
    k = k0
    while k <= k1:
        if k in windows:
            j, kc, hi = windows[k]
            cp = cps[j]
            prev_p, nxt = poly[-1], route_xy[hi + 1]
            tan = nxt - prev_p
            tan = tan / (np.hypot(*tan) or 1.0)
            before, after = cp - half * tan, cp + half * tan
            if seg_ok(prev_p, before) and seg_ok(before, cp) and seg_ok(cp, after) and seg_ok(after, nxt):
                poly += [before, cp]
                fixed.append(len(poly) - 1)
                poly.append(after)
                helpers += [len(poly) - 3, len(poly) - 1]
                k = hi + 1
                continue
            # no smooth way through the checkpoint: the lattice's nodes, the checkpoint in place of its node
            for kk in range(k, hi + 1):
                if kk == kc and seg_ok(poly[-1], cp) and seg_ok(cp, route_xy[kk + 1]):
                    poly.append(cp)
                    fixed.append(len(poly) - 1)
                else:
                    poly.append(route_xy[kk])
            k = hi + 1
            continue
        poly.append(route_xy[k])
        k += 1
    base = len(poly)
    poly += tail
    fixed += [base + i for i in tail_fixed]
    if len(tail) == 2:
        helpers.append(base)
    if np.hypot(*(poly[-1] - end_cp)) > 1e-9:
        poly.append(end_cp)
    return np.array(poly), fixed, helpers


def _search_leg(lat: Lattice, start_node: int, state, target_node: int, target_heading: int, loss: int, gain: float):
    """One leg: (states after the start, their v_hat, their cost, final state, heading missed, turn limit
    dropped) or None when the target is unreachable.

    The search first keeps 45 deg turns a node apart (a turning radius the
    smoothing can round within the car's); a leg that needs sharper turns is
    searched again without that rule.

    When the target cannot be reached with ``target_heading``, the search has
    settled every state it can reach, so the cheapest arrival with any other
    heading is taken from it (flagged as heading missed) without a second search.
    """
    h0, v0, om0, c0, free = state
    H = lat.headings
    if start_node == target_node and (target_heading < 0 or target_heading == h0):
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), state, False, False
    ws = _workspace(lat.rows * lat.cols * H * 2)
    missed_fallback = None
    for attempt, wide_turn in enumerate((WIDE_TURN_RAD[H], math.inf)):
        reached, goal = run_lattice_search(
            ws, lat.edge_ok, lat.weight, lat.mark, lat.moves, lat.move_len, lat.move_angle, lat.max_turn,
            start_node, h0, v0, om0, c0, free, target_node, target_heading, loss, gain, 1.0, wide_turn)
        if reached:
            return _leg_result(ws, goal, H, missed=False, relaxed=attempt > 0)
        if target_heading >= 0 and missed_fallback is None:
            # every reachable state is settled: the cheapest arrival with another heading, if any
            arrivals = ws.cost[target_node * H * 2:(target_node + 1) * H * 2]
            if np.isfinite(arrivals).any():
                goal = target_node * H * 2 + int(np.argmin(arrivals))
                missed_fallback = _leg_result(ws, goal, H, missed=True, relaxed=attempt > 0)
    return missed_fallback


def _leg_result(ws, goal: int, H: int, missed: bool, relaxed: bool):
    states = lattice_backtrack(ws.parent, goal)
    final = (int((goal >> 1) % H), float(ws.vel[goal]), float(ws.om[goal]), float(ws.cost[goal]), True)
    return states, ws.vel[states].copy(), ws.cost[states].copy(), final, missed, relaxed


_WORKSPACES: dict[int, LatticeWorkspace] = {}


def _workspace(n_states: int) -> LatticeWorkspace:
    """The search arrays for this state count, kept between plans (only the last size is kept)."""
    ws = _WORKSPACES.get(n_states)
    if ws is None:
        _WORKSPACES.clear()
        ws = _WORKSPACES[n_states] = LatticeWorkspace(n_states)
    return ws


# ============================================================================ seed mode
def _plan_seed(grid, cps, start_heading, end_heading, planner, vehicle) -> PlanResult:
    res = grid.resolution_m
    warnings: list[str] = []
    if planner.headings != 8:
        warnings.append("seed mode: planner.headings is ignored (the seed has 8 moves)")
    if planner.grid_spacing_m is not None:
        warnings.append("seed mode: planner.grid_spacing_m is ignored (the seed uses floor(1 m / resolution))")
    forbidden = forbidden_distance_m(planner, vehicle)
    safe = seed_safety_matrix(grid.codes, res, planner.safe_distance_m, forbidden)
    layers = layers_from_safe(safe, forbidden, planner.safe_distance_m)
    rc = grid.world_to_cell(cps)
    points_px = np.column_stack([rc[:, 1] + 1, rc[:, 0] + 1]).astype(float)
    a_start = math.degrees(start_heading) % 360.0
    a_end = math.degrees(end_heading) % 360.0
    route = seed_plan(grid.codes, safe, res, points_px, a_start, a_end, planner.loss)
    warnings += route.warnings
    if not route.reached:
        raise PlanningError(
            f"seed planner: no route from checkpoint 0 at ({cps[0][0]:.2f}, {cps[0][1]:.2f}) m to the next "
            "checkpoint (the seed plans nothing when its first sub-path fails): check the road joins them, the "
            "start heading, and planner.forbidden_distance_m")
    samples_px = seed_smooth(route.run_points_px, route.checkpoints_px, res, planner.sample_spacing_m,
                             planner.aware_distance_m)
    xy = grid.cell_to_world(samples_px[:, ::-1] - 1.0)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s_m = np.concatenate([[0.0], np.cumsum(seg)])
    d = np.diff(xy, axis=0)
    th = np.arctan2(d[:, 1], d[:, 0])
    heading = wrap_angle(np.append(th, th[-1]))
    # The seed's spline starts at the checkpoint and can first step towards the Dijkstra's first run point
    # behind it (a spur of a fraction of a pixel, kept: the seed's figures count it). The start heading is
    # where the path goes, not that step: the car starts along it (on IST_campus the spur points east on
    # a road driven west, and a car started east is lost at once).
    away = np.flatnonzero(np.hypot(*(xy - xy[0]).T) >= grid_gap_px(res) * res)
    if len(away):
        heading[0] = math.atan2(xy[away[0], 1] - xy[0, 1], xy[away[0], 0] - xy[0, 0])
    un = np.unwrap(heading)
    curvature = np.gradient(un, s_m) if len(xy) > 2 else np.zeros(len(xy))
    route_xy = grid.cell_to_world(route.run_points_px[:, ::-1] - 1.0)
    v_hat = seed_speed_profile(samples_px, grid.codes, planner.sample_spacing_m)
    on_samples = cells_admissible(layers.admissible, grid.world_to_cell_float(xy))
    on_road = bool(on_samples.all())
    if not on_road:
        warnings.append(f"seed mode: {int((~on_samples).sum())} path samples lie on forbidden or off-road cells "
                        "(the seed does not check its spline against the map)")
    # the seed's Table XI figures are its smoothing statistics (G10 step 8), on the sampled path
    gap = grid_gap_px(res)
    distance = float(s_m[-1])
    mean_kmh = vehicle.max_speed_kmh * float(np.mean(v_hat))
    dur = 3.6 * distance / mean_kmh if mean_kmh > 0 else float("inf")
    straight = float(np.hypot(*(xy[-1] - xy[0])))
    e0, e1 = orientation_errors_deg(xy, s_m, start_heading, end_heading)
    skipped = route.skipped_indices
    metrics = PlanMetrics(
        distance_m=distance, predicted_duration_s=dur, mean_velocity_kmh=mean_kmh,
        speed_kmh=3.6 * straight / dur if dur > 0 else 0.0,
        initial_orientation_error_deg=e0, final_orientation_error_deg=e1, plan_time_s=0.0,
        n_samples=len(xy), sample_spacing_m=planner.sample_spacing_m, checkpoints_skipped=skipped,
        on_road=on_road)
    path = ReferencePath(xy=xy, heading=heading, curvature=curvature, s_m=s_m, v_hat=v_hat,
                         checkpoints_xy=cps[route.kept_indices], sample_spacing_m=planner.sample_spacing_m)
    return PlanResult(path=path, metrics=metrics, warnings=warnings, checkpoints_skipped=skipped,
                      route_xy=route_xy, route_cost=route.rows[:, 2], route_v_hat=route.rows[:, 3],
                      safety=layers, mode="seed", grid_spacing_m=gap * res,
                      extras={"run_points_px": route.run_points_px, "samples_px": samples_px,
                              "dijkstra_distance_m": gap * res * float(route.rows[-1, 4]),
                              "dijkstra_mean_velocity_kmh": vehicle.max_speed_kmh * float(np.mean(route.rows[:, 3]))})
