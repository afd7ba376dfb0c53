"""Seed mode in the world frame: the one place where :mod:`.seed`'s pixel frame meets ours.

World checkpoints become the seed's 1-based ``[col, row]`` pixels, the seed
plans and smooths there (:mod:`.seed`), and its samples come back as world
metres with headings, curvature and the seed's figures.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.guidance.result import PathSamples, PlanningError, PlanRequest, PlanResult, RouteTrace, finish_plan
from cosim.guidance.safety import layers_from_safe, seed_safety_matrix
from cosim.guidance.seed import SeedRoute, seed_plan, seed_smooth, seed_speed_profile
from cosim.world.polyline import arc_length
from cosim.world.state import wrap_angle


def plan_seed(req: PlanRequest) -> PlanResult:
    """The seed's plan (safety matrix, cell Dijkstra, its spline) through the request's checkpoints."""
    grid, planner, cps = req.grid, req.planner, req.checkpoints_xy
    res = grid.resolution_m
    warnings: list[str] = []
    if planner.headings != 8:
        warnings.append("seed mode: planner.headings is ignored (the seed has 8 moves)")
    if planner.grid_spacing_m is not None:
        warnings.append("seed mode: planner.grid_spacing_m is ignored (the seed uses floor(1 m / resolution))")
    forbidden = req.forbidden_distance_m
    safe = seed_safety_matrix(grid.codes, res, planner.safe_distance_m, forbidden)
    layers = layers_from_safe(safe, forbidden, planner.safe_distance_m)
    rc = grid.world_to_cell(cps)
    points_px = np.column_stack([rc[:, 1] + 1, rc[:, 0] + 1]).astype(float)
    a_start = math.degrees(req.start_heading_rad) % 360.0
    a_end = math.degrees(req.end_heading_rad) % 360.0
    route = seed_plan(grid.codes, safe, res, points_px, a_start, a_end, planner.loss)
    warnings += route.warnings
    if not route.reached:
        raise PlanningError(
            f"seed planner: no route from checkpoint 0 at ({cps[0][0]:.2f}, {cps[0][1]:.2f}) m to the next "
            "checkpoint (the seed plans nothing when its first sub-path fails): check the road joins them, the "
            "start heading, and planner.forbidden_distance_m")
    samples_px = seed_smooth(route.run_points_px, route.checkpoints_px, res, planner.sample_spacing_m,
                             planner.aware_distance_m)
    samples = _seed_samples(req, route, samples_px)
    trace = RouteTrace(xy=grid.cell_to_world(route.run_points_px[:, ::-1] - 1.0), cost=route.rows[:, 2],
                       v_hat=route.rows[:, 3])
    spacing_m = req.node_spacing_m
    extras = {"run_points_px": route.run_points_px, "samples_px": samples_px,
              "dijkstra_distance_m": spacing_m * float(route.rows[-1, 4]),
              "dijkstra_mean_velocity_kmh": req.vehicle.max_speed_kmh * float(np.mean(route.rows[:, 3])),
              "seed_statistics": seed_statistics(samples_px, res, samples.v_hat, req.vehicle.max_speed_kmh,
                                                 a_start, a_end)}
    return finish_plan(req, "seed", samples, layers, trace, warnings, extras)


def _seed_samples(req: PlanRequest, route: SeedRoute, samples_px: np.ndarray) -> PathSamples:
    """The seed's samples in world metres, their headings and curvature, and the seed's figures."""
    grid = req.grid
    xy = grid.cell_to_world(samples_px[:, ::-1] - 1.0)
    s_m = arc_length(xy)
    d = np.diff(xy, axis=0)
    th = np.arctan2(d[:, 1], d[:, 0])
    heading = wrap_angle(np.append(th, th[-1]))
    # The seed's spline starts at the checkpoint and can first step towards the Dijkstra's first run point
    # behind it (a spur of a fraction of a pixel, kept: the seed's figures count it). The start heading is
    # where the path goes, not that step: the car starts along it (on IST_campus the spur points east on
    # a road driven west, and a car started east is lost at once).
    away = np.flatnonzero(np.hypot(*(xy - xy[0]).T) >= req.node_spacing_m)
    if len(away):
        heading[0] = math.atan2(xy[away[0], 1] - xy[0, 1], xy[away[0], 0] - xy[0, 0])
    un = np.unwrap(heading)
    curvature = np.gradient(un, s_m) if len(xy) > 2 else np.zeros(len(xy))
    v_hat = seed_speed_profile(samples_px, grid.codes, req.planner.sample_spacing_m)
    # the seed's Table XI figures are its smoothing statistics (G10 step 8), on the sampled path
    distance = float(s_m[-1])
    mean_kmh = req.vehicle.max_speed_kmh * float(np.mean(v_hat))
    dur = 3.6 * distance / mean_kmh if mean_kmh > 0 else float("inf")
    return PathSamples(xy=xy, heading=heading, curvature=curvature, s_m=s_m, v_hat=v_hat,
                       predicted_duration_s=dur, mean_velocity_kmh=mean_kmh,
                       checkpoints_kept=route.kept_indices, checkpoints_skipped=route.skipped_indices)


#: the seed's orientation windows over the smoothed path (G10 step 8): the first 1 m, the last 2 m
SEED_START_WINDOW_M = 1.0
SEED_END_WINDOW_M = 2.0


def seed_statistics(samples_px: np.ndarray, resolution_m: float, v_hat: np.ndarray, max_speed_kmh: float,
                    start_deg: float, end_deg: float) -> dict[str, float]:
    """The seed's own smoothing statistics (G10 step 8), with the plan's key names.

    In the seed's pixel frame: distance = the samples' length times the scale; mean velocity = v_max times
    the mean of its speed profile; duration = distance / mean; straight-line speed = first to last sample
    over the duration; orientation = the median of the samples' headings (``atan2`` of consecutive samples,
    the last repeating, the row axis flipped so angles turn counter-clockwise on screen as the requested
    ones do) over the first 1 m and the last 2 m; each error = the shortest difference between that median
    and the request, in degrees. The median is taken of the angles themselves, as the seed does, so a path
    heading near +-180 deg gets the seed's figure, not ours (ours takes the median of the differences).
    """
    px = np.asarray(samples_px, float)
    d = np.diff(px, axis=0)
    alpha = np.degrees(np.arctan2(-d[:, 1], d[:, 0])) if len(d) else np.zeros(1)
    alpha = np.append(alpha, alpha[-1])
    s_m = np.concatenate([[0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))]) * resolution_m
    distance = float(s_m[-1])
    mean_kmh = float(max_speed_kmh) * float(np.mean(v_hat)) if len(v_hat) else 0.0
    duration = 3.6 * distance / mean_kmh if mean_kmh > 0 else float("inf")
    straight_m = float(np.hypot(*(px[-1] - px[0]))) * resolution_m
    first = alpha[s_m <= SEED_START_WINDOW_M]
    last = alpha[s_m >= distance - SEED_END_WINDOW_M]
    start = float(np.median(first if len(first) else alpha[:1]))
    end = float(np.median(last if len(last) else alpha[-1:]))

    def err(a: float, b: float) -> float:
        return abs(math.degrees(wrap_angle(math.radians(a - b))))

    return {"distance_m": distance, "predicted_duration_s": duration, "mean_velocity_kmh": mean_kmh,
            "speed_kmh": 3.6 * straight_m / duration if duration > 0 and math.isfinite(duration) else 0.0,
            "initial_orientation_error_deg": err(start, start_deg),
            "final_orientation_error_deg": err(end, end_deg)}
