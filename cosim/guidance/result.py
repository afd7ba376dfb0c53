"""What a plan is asked for and what it gives, and the finishing step both planner modes end with.

``plan_route`` (:mod:`.planner`) resolves the request once; each mode
(:mod:`.default_mode`, :mod:`.seed_mode`) turns it into sampled path figures
(:class:`PathSamples`) and hands them to :func:`finish_plan`, which checks the
samples against the map, measures the orientation errors and assembles the
:class:`PlanResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError
from cosim.guidance.lattice import cells_admissible
from cosim.guidance.metrics import PlanMetrics, orientation_errors_deg
from cosim.guidance.safety import SafetyLayers
from cosim.scenario import PlannerConfig, VehicleConfig
from cosim.world.grid import OccupancyGrid
from cosim.world.state import ReferencePath


class PlanningError(CosimError):
    """No plan: a checkpoint off the grid or the road, or an unreachable first leg."""


@dataclass(frozen=True)
class PlanRequest:
    """A checked plan request with its configuration resolved (see ``planner.forbidden_distance_m``)."""

    grid: OccupancyGrid
    checkpoints_xy: np.ndarray      # (K, 2) world m, start first, on the map and the road
    start_heading_rad: float
    end_heading_rad: float
    planner: PlannerConfig
    vehicle: VehicleConfig
    forbidden_distance_m: float
    node_gap_cells: int             # planner node spacing in grid cells

    @property
    def node_spacing_m(self) -> float:
        return self.node_gap_cells * self.grid.resolution_m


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
    safety: SafetyLayers | None     # None in lanes mode (its layers exist near the route only)
    mode: str = "default"
    grid_spacing_m: float = 0.0
    extras: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PathSamples:
    """A mode's sampled path and predicted figures, the input of :func:`finish_plan`."""

    xy: np.ndarray                  # (N, 2) world m
    heading: np.ndarray             # (N,) rad
    curvature: np.ndarray           # (N,) 1/m
    s_m: np.ndarray                 # (N,) arc length
    v_hat: np.ndarray               # (N,) predicted velocity, 1 = map maximum
    predicted_duration_s: float
    mean_velocity_kmh: float
    checkpoints_kept: list[int]     # rows of the request's checkpoints the path passes
    checkpoints_skipped: list[int]
    speed_limit_mps: np.ndarray | None = None     # (N,) the lanes' speed limits (lanes mode)


@dataclass(frozen=True)
class RouteTrace:
    """The search's route for plots: planner nodes (world m), cumulative cost, simulated velocity."""

    xy: np.ndarray
    cost: np.ndarray
    v_hat: np.ndarray


def finish_plan(req: PlanRequest, mode: str, samples: PathSamples, layers: SafetyLayers | None, route: RouteTrace,
                warnings: list[str], extras: dict, on_road_of=None) -> PlanResult:
    """Every mode's last step: every sample checked on the admissible cells, the figures, the result.

    ``on_road_of(xy) -> bool array`` replaces the check on ``layers.admissible`` (lanes mode keeps its
    layers near the route only, and ``layers`` is None). Appends the off-road warning to ``warnings``
    when a sample lies on a forbidden or off-road cell.
    """
    xy, s_m = samples.xy, samples.s_m
    # every sample is judged, the checkpoints included (default mode warned about one in the forbidden band)
    on_samples = (on_road_of(xy) if on_road_of is not None
                  else cells_admissible(layers.admissible, req.grid.world_to_cell_float(xy)))
    on_road = bool(on_samples.all())
    if not on_road:
        warnings.append(_off_road_warning(mode, xy[~on_samples]))
    dur = samples.predicted_duration_s
    e0, e1 = orientation_errors_deg(xy, s_m, req.start_heading_rad, req.end_heading_rad)
    skipped = sorted(samples.checkpoints_skipped)
    spacing_m = req.planner.sample_spacing_m
    metrics = PlanMetrics(
        distance_m=float(s_m[-1]), predicted_duration_s=dur, mean_velocity_kmh=samples.mean_velocity_kmh,
        speed_kmh=3.6 * float(np.hypot(*(xy[-1] - xy[0]))) / dur if dur > 0 else 0.0,
        initial_orientation_error_deg=e0, final_orientation_error_deg=e1, plan_time_s=0.0,
        n_samples=len(xy), sample_spacing_m=spacing_m, checkpoints_skipped=skipped, on_road=on_road)
    path = ReferencePath(xy=xy, heading=samples.heading, curvature=samples.curvature, s_m=s_m, v_hat=samples.v_hat,
                         checkpoints_xy=req.checkpoints_xy[samples.checkpoints_kept], sample_spacing_m=spacing_m,
                         speed_limit_mps=samples.speed_limit_mps)
    return PlanResult(path=path, metrics=metrics, warnings=warnings, checkpoints_skipped=list(skipped),
                      route_xy=route.xy, route_cost=route.cost, route_v_hat=route.v_hat, safety=layers,
                      mode=mode, grid_spacing_m=req.node_spacing_m, extras=extras)


def _off_road_warning(mode: str, bad_xy: np.ndarray) -> str:
    if mode == "seed":
        return (f"seed mode: {len(bad_xy)} path samples lie on forbidden or off-road cells "
                "(the seed does not check its spline against the map)")
    return (f"{len(bad_xy)} path samples lie on forbidden or off-road cells "
            f"(first at ({bad_xy[0][0]:.2f}, {bad_xy[0][1]:.2f}) m)")
