"""plan_route: checkpoints in, smoothed reference path and predicted figures out.

Three modes (``planner.mode``; ``auto``, the default, is ``lanes`` on a map with a SUMO net and
``grid`` on one without, see :func:`planner_mode`):

* ``lanes`` — lane-level: checkpoints snapped to the SUMO net's car lanes,
  sumolib's router, the path along lane centre lines and, through junctions,
  the internal lanes of the connections taken; see :mod:`.lanes_mode`. Needs
  the net's :class:`cosim.world.lane_network.LaneNetwork`.
* ``grid`` (also called ``default``, its old name) — distance-transform safety layers, A* over (node, heading)
  with 8 or 16 headings and the seed's simulated velocities, per-edge
  collision checks, clamped cubic B-splines checked against the map, exact
  start/end headings through straight lead-in/lead-out pieces.
* ``seed`` — the seed's exact rules (safety matrix, cell-only Dijkstra with its
  heap, quadratic rational B-spline, 0.05 m resampling); see :mod:`.seed`.

On a tiled grid (an import, :class:`cosim.world.grid.TiledGrid`) the grid and seed modes search the
window of the checkpoints' box grown by :data:`GRID_SEARCH_MARGIN_M`, and lanes mode reads only the
corridor around its lanes, so no plan holds the whole map.

This module checks the request, resolves the forbidden distance and the node
spacing once, and hands a :class:`.result.PlanRequest` to the mode
(:mod:`.default_mode`, :mod:`.seed_mode`); both end with
:func:`.result.finish_plan`.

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

import time

import numpy as np

from cosim.guidance.lanes_mode import plan_lanes
from cosim.guidance.lattice import grid_gap_px
from cosim.guidance.result import PlanningError, PlanRequest, PlanResult
from cosim.scenario import PlannerConfig, VehicleConfig
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import LaneNetwork

#: the grid and seed modes search a tiled (imported) map in the checkpoints' box grown by this much (m)
GRID_SEARCH_MARGIN_M = 150.0
#: the seed's forbidden distance, the seed-mode default (m)
SEED_FORBIDDEN_DISTANCE_M = 1.0


def plan_route(grid: OccupancyGrid, checkpoints_xy: np.ndarray, start_heading_rad: float, end_heading_rad: float,
               planner: PlannerConfig, vehicle: VehicleConfig, lanes: LaneNetwork | None = None,
               blocked_lane_ids: tuple[str, ...] = ()) -> PlanResult:
    """Plan, smooth and measure a route through ``checkpoints_xy`` (world m, start first).

    ``lanes``: the map's car lanes, needed by lanes mode (see :func:`planner_mode`).
    ``blocked_lane_ids`` (lanes mode): lanes the start may not stay in (see :meth:`.lane_route.LaneGraph.route`).
    """
    t0 = time.perf_counter()
    mode = planner_mode(planner, lanes is not None)
    if mode == "lanes":
        if lanes is None:
            raise PlanningError(f"planner.mode = 'lanes' needs the map {grid.name!r}'s SUMO net, and it has none: "
                                "import the map with a net (`cosim import osm|drawing|net`), or set "
                                "planner.mode = 'grid'")
        cps = _checkpoint_array(checkpoints_xy)
    else:
        cps = check_checkpoints(grid, checkpoints_xy)
        if grid.tiled:  # a grid search over an imported map: the box around the checkpoints, not the map
            grid = grid.around(cps, GRID_SEARCH_MARGIN_M)
    req = PlanRequest(grid=grid, checkpoints_xy=cps,
                      start_heading_rad=start_heading_rad, end_heading_rad=end_heading_rad, planner=planner,
                      vehicle=vehicle, forbidden_distance_m=forbidden_distance_m(planner, vehicle),
                      node_gap_cells=grid_gap_cells(grid, planner))
    if mode == "lanes":
        result = plan_lanes(req, lanes, blocked_lane_ids)
    elif mode == "seed":  # the grid modes' searches are numba's (~100 MB, 0.5 s): lanes mode never loads them
        from cosim.guidance.seed_mode import plan_seed

        result = plan_seed(req)
    else:
        from cosim.guidance.default_mode import plan_default

        result = plan_default(req)
    result.metrics.plan_time_s = time.perf_counter() - t0
    return result


def planner_mode(planner: PlannerConfig, has_lanes: bool) -> str:
    """The mode a plan uses: ``lanes``, ``grid`` or ``seed``.

    ``auto`` (the default) is ``lanes`` when the map's lanes are there (the map has a SUMO net) and
    ``grid`` otherwise; ``default`` is ``grid``'s old name.
    """
    mode = planner.mode
    if mode == "auto":
        return "lanes" if has_lanes else "grid"
    return "grid" if mode == "default" else mode


def wants_lanes(planner: PlannerConfig) -> bool:
    """Whether the plan uses the net's lanes when the map has a net (the caller then loads them)."""
    return planner_mode(planner, True) == "lanes"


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


def check_checkpoints(grid: OccupancyGrid, checkpoints_xy: np.ndarray) -> np.ndarray:
    """The checkpoints as a (K, 2) float array; a PlanningError naming the first off the map or the road."""
    cps = _checkpoint_array(checkpoints_xy)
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




def _checkpoint_array(checkpoints_xy: np.ndarray) -> np.ndarray:
    """The checkpoints as a (K >= 2, 2) array of finite floats, else a PlanningError saying so."""
    cps = np.asarray(checkpoints_xy, dtype=float)
    if cps.ndim != 2 or cps.shape[1] != 2 or len(cps) < 2:
        raise PlanningError(f"route.checkpoints: need at least two [x, y] points in metres, got shape {cps.shape}")
    if not np.isfinite(cps).all():
        raise PlanningError("route.checkpoints: every coordinate must be a finite number")
    return cps
