"""The plan plot: the path over the map with the checkpoints, and the cost and simulated velocities along it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.guidance import PlanResult
from cosim.world.codes import CODE_COLOURS_RGB
from cosim.world.grid import OccupancyGrid
from cosim.world.polyline import arc_length

#: tint of the road cells the reference point may not enter (closer than the forbidden distance)
FORBIDDEN_RGB = (150, 70, 70)


def map_image(grid: OccupancyGrid, admissible: np.ndarray | None = None) -> np.ndarray:
    """RGB image (H, W, 3) of the grid in the seed's colours, the forbidden road band tinted."""
    lut = np.zeros((256, 3), dtype=np.uint8)
    for code, rgb in CODE_COLOURS_RGB.items():
        lut[int(code)] = rgb
    img = lut[grid.codes]
    if admissible is not None:
        band = (grid.codes != 0) & ~admissible
        img[band] = FORBIDDEN_RGB
    return img


#: an imported (tiled) map is drawn this far around the route (m): the plot zooms on the route anyway
PLOT_WINDOW_MARGIN_M = 60.0


def plot_window(grid: OccupancyGrid, result: PlanResult,
                checkpoints_xy: np.ndarray | None = None) -> tuple[OccupancyGrid, np.ndarray | None]:
    """The grid the plot draws and the safety layer's admissible cells on it.

    A tiled map is never read whole: a grid-mode plan's own search window (the planner's box around
    ``checkpoints_xy``, where its safety layers are) or else the window around the route.
    """
    admissible = result.safety.admissible if result.safety is not None else None
    if not grid.tiled:
        return grid, admissible
    if admissible is not None and checkpoints_xy is not None:
        from cosim.guidance.planner import GRID_SEARCH_MARGIN_M

        window = grid.around(np.asarray(checkpoints_xy, float).reshape(-1, 2), GRID_SEARCH_MARGIN_M)
        if window.shape == admissible.shape:
            return window, admissible
    path = result.path
    pts = [path.xy, result.route_xy.reshape(-1, 2)]
    if path.checkpoints_xy is not None:
        pts.append(np.asarray(path.checkpoints_xy, float).reshape(-1, 2))
    return grid.around(np.concatenate(pts), PLOT_WINDOW_MARGIN_M), None


def plot_plan(grid: OccupancyGrid, result: PlanResult, out_path: str | Path, max_speed_kmh: float,
              title: str | None = None, dpi: int = 130, checkpoints_xy: np.ndarray | None = None) -> Path:
    """Write the plan plot as a PNG and return its path (``checkpoints_xy``: the plan's request, so that a
    grid-mode plan on an imported map is drawn on its own search window with its safety band)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    path = result.path
    m = result.metrics
    fig = plt.figure(figsize=(13, 7.5))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.35, 1.0], hspace=0.3, wspace=0.18)
    ax_map = fig.add_subplot(gs[:, 0])
    grid, admissible = plot_window(grid, result, checkpoints_xy)
    x0, y0, x1, y1 = grid.bounds_xy_m
    ax_map.imshow(map_image(grid, admissible), extent=(x0, x1, y0, y1), interpolation="nearest")
    ax_map.plot(result.route_xy[:, 0], result.route_xy[:, 1], color="white", lw=0.6, alpha=0.6,
                label="lane centre lines" if result.mode == "lanes" else "search route")
    if len(path) > 1:
        seg = np.stack([path.xy[:-1], path.xy[1:]], axis=1)
        v = path.v_hat[:-1] * max_speed_kmh if path.v_hat is not None else np.zeros(len(seg))
        lc = LineCollection(seg, cmap="viridis", linewidths=2.0)
        lc.set_array(v)
        lc.set_clim(0, max_speed_kmh)
        ax_map.add_collection(lc)
        fig.colorbar(lc, ax=ax_map, orientation="horizontal", fraction=0.04, pad=0.08,
                     label="predicted speed [km/h]")
    cps = path.checkpoints_xy if path.checkpoints_xy is not None else np.zeros((0, 2))
    ax_map.scatter(cps[:, 0], cps[:, 1], s=60, c="red", marker="o", edgecolors="white", zorder=5,
                   label="checkpoints")
    for i, p in enumerate(cps):
        ax_map.annotate(str(i), p, xytext=(4, 4), textcoords="offset points", color="red", fontsize=9)
    # zoom on the route with a margin
    pad = 15.0
    pts = np.vstack([path.xy, result.route_xy]) if len(result.route_xy) else path.xy
    ax_map.set_xlim(max(x0, pts[:, 0].min() - pad), min(x1, pts[:, 0].max() + pad))
    ax_map.set_ylim(max(y0, pts[:, 1].min() - pad), min(y1, pts[:, 1].max() + pad))
    ax_map.set_xlabel("x [m]")
    ax_map.set_ylabel("y [m]")
    ax_map.set_aspect("equal")
    ax_map.legend(loc="upper left", fontsize=7, framealpha=0.7)
    from cosim.report.legend import add_occupancy_legend, codes_in
    from cosim.report.run_view import map_crop
    view = map_crop(grid, *ax_map.get_xlim(), *ax_map.get_ylim())
    add_occupancy_legend(ax_map, codes_in(view.codes), loc="lower left", bbox_to_anchor=(0.0, 1.07), ncol=4)
    ax_map.set_title(title or f"plan on {grid.name} ({result.mode} mode)")

    s_route = arc_length(result.route_xy)
    ax_cost = fig.add_subplot(gs[0, 1])
    lanes = result.mode == "lanes"
    if lanes:  # no search cost: the path's curvature, which the lane corridor and the car's radius bound
        ax_cost.plot(path.s_m, np.abs(path.curvature), color="tab:red", lw=1.0)
        ax_cost.set_ylabel("|curvature| [1/m]")
        ax_cost.set_xlabel("distance [m]")
        ax_cost.set_title(f"curvature along the path (max {result.extras.get('max_curvature_per_m', 0.0):.2f} 1/m)")
    else:
        ax_cost.plot(s_route, result.route_cost, color="tab:red", lw=1.2)
        ax_cost.set_ylabel("search cost (cumulative)")
        ax_cost.set_xlabel("distance along the search route [m]")
        ax_cost.set_title("cost along the path")
    ax_cost.grid(alpha=0.3)
    if result.safety is not None:
        ax_w = ax_cost.twinx()
        rc = grid.world_to_cell(result.route_xy)
        rc[:, 0] = np.clip(rc[:, 0], 0, grid.height - 1)
        rc[:, 1] = np.clip(rc[:, 1], 0, grid.width - 1)
        ax_w.plot(s_route, 1.0 + result.safety.weight[rc[:, 0], rc[:, 1]], color="tab:gray", lw=0.8, alpha=0.8)
        ax_w.set_ylabel("cost multiplier 1 + w", color="tab:gray")

    ax_v = fig.add_subplot(gs[1, 1])
    if lanes:  # each lane's limit holds from its first point on
        ax_v.step(s_route, result.route_v_hat * max_speed_kmh, where="post", color="tab:orange", lw=1.0,
                  label="lanes: speed limit (capped at the car's)")
    else:
        ax_v.plot(s_route, result.route_v_hat * max_speed_kmh, color="tab:orange", lw=1.0, label="search: simulated v")
    if path.v_hat is not None:
        ax_v.plot(path.s_m, path.v_hat * max_speed_kmh, color="tab:blue", lw=1.2, label="path: predicted speed")
    ax_v.set_xlabel("distance [m]")
    ax_v.set_ylabel("velocity [km/h]")
    ax_v.set_ylim(0, max_speed_kmh * 1.08)
    ax_v.grid(alpha=0.3)
    ax_v.legend(fontsize=8, loc="lower center")
    ax_v.set_title(f"{m.distance_m:.1f} m, {m.predicted_duration_s:.1f} s, mean {m.mean_velocity_kmh:.1f} km/h, "
                   f"heading errors {m.initial_orientation_error_deg:.1f} / {m.final_orientation_error_deg:.1f} deg",
                   fontsize=9)
    fig.savefig(out_path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out_path


# ----------------------------------------------------------------------------- `cosim plan` helpers
#: table rows: (DESIGN key, label, unit, format)
_TABLE_ROWS = (
    ("distance_m", "distance", "m", "{:.2f}"),
    ("predicted_duration_s", "predicted duration", "s", "{:.2f}"),
    ("mean_velocity_kmh", "mean velocity", "km/h", "{:.2f}"),
    ("speed_kmh", "straight-line speed", "km/h", "{:.2f}"),
    ("initial_orientation_error_deg", "initial orientation error", "deg", "{:.2f}"),
    ("final_orientation_error_deg", "final orientation error", "deg", "{:.2f}"),
    ("plan_time_s", "plan time", "s", "{:.3f}"),
    ("n_samples", "samples", "", "{}"),
    ("sample_spacing_m", "sample spacing", "m", "{:.3f}"),
    ("checkpoints_skipped", "checkpoints skipped", "", "{}"),
    ("on_road", "on road (drivable, not forbidden)", "", "{}"),
)


#: the keys of the seed's own statistics (seed mode: ``seed_statistics``), a column beside ours
SEED_STATISTICS_KEYS = ("distance_m", "predicted_duration_s", "mean_velocity_kmh", "speed_kmh",
                        "initial_orientation_error_deg", "final_orientation_error_deg")


def plan_table(metrics_json: dict, title: str = "") -> str:
    """The predicted figures as an aligned text table (the seed's Table XI plus our keys); in seed mode a
    second column gives the seed's own statistics (``metrics_json["seed_statistics"]``)."""
    lines = [title] if title else []
    width = max(len(label) for _, label, _, _ in _TABLE_ROWS)
    seed = metrics_json.get("seed_statistics")
    if seed:
        lines.append(f"  {'':<{width}}  {'ours':>10}      {'seed':>10}")
    for key, label, unit, fmt in _TABLE_ROWS:
        v = metrics_json[key]
        if key == "checkpoints_skipped":
            v = ", ".join(str(i) for i in v) if v else "none"
            text = str(v)
        else:
            text = fmt.format(v)
        line = f"  {label:<{width}}  {text:>10} {unit:<4}"
        if seed and key in seed:
            line += f" {fmt.format(seed[key]):>10} {unit}"
        lines.append(line.rstrip())
    if seed:
        lines.append("  seed: the seed's own statistics of its smoothed path (its G10 step 8: its speed profile, "
                     "median heading over the first 1 m and the last 2 m)")
    return "\n".join(lines)


def plan_scenario(scenario, scenario_dir: Path | None,
                  grid: OccupancyGrid | None = None) -> tuple[OccupancyGrid, PlanResult]:
    """Plan the scenario's route on its map (what `cosim plan` and the master do before tick 0).

    ``scenario_dir``: the scenario's folder (where a relative map path starts); ``grid``: the scenario's
    map, when the caller has loaded it already.
    """
    from cosim.guidance import plan_route
    from cosim.guidance.planner import wants_lanes
    from cosim.scenario import resolve_map_dir, resolve_net_file
    from cosim.lane_cache import cached_lane_network

    if grid is None:
        grid = OccupancyGrid.load(resolve_map_dir(scenario, scenario_dir))
    route = scenario.route
    net_file = resolve_net_file(scenario, scenario_dir) if wants_lanes(scenario.planner) else None
    result = plan_route(grid, np.asarray(route.checkpoints, dtype=float).reshape(-1, 2),
                        route.start_heading_rad, route.end_heading_rad,
                        scenario.planner, scenario.vehicle,
                        lanes=cached_lane_network(net_file) if net_file is not None else None)
    return grid, result


def plot_target(plot: str | Path, scenario_name: str) -> Path:
    """`--plot PATH`: a PNG file, or a folder (existing, or written with a trailing slash) to put it in."""
    p = Path(plot)
    if p.is_dir() or str(plot).endswith(("/", "\\")) or p.suffix == "":
        return p / f"{scenario_name}_plan.png"
    return p


def plan_geojson(grid: OccupancyGrid, result: PlanResult, scenario_name: str = "") -> dict:
    """The planned path (LineString) and its checkpoints (Points) as GeoJSON lon/lat, the plan's figures as
    the path's properties. The grid must be georeferenced (else a GeoreferenceError saying so)."""
    from cosim.world.georef import path_to_geojson, world_to_latlon

    figures = result.metrics.to_json()
    gj = path_to_geojson(grid, result.path.xy, {"scenario": scenario_name, "kind": "planned_path", **figures})
    cps = result.path.checkpoints_xy if result.path.checkpoints_xy is not None else np.zeros((0, 2))
    for i, (lat, lon) in enumerate(world_to_latlon(grid.georeference, np.asarray(cps, float).reshape(-1, 2))):
        gj["features"].append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [float(lon), float(lat)]},
                               "properties": {"kind": "checkpoint", "index": i,
                                              "xy_m": [float(cps[i][0]), float(cps[i][1])]}})
    return gj


def write_plan_geojson(grid: OccupancyGrid, result: PlanResult, out: str | Path, scenario_name: str = "") -> Path:
    """`cosim plan --geojson FILE`: write :func:`plan_geojson` to FILE (a folder gets <scenario>_plan.geojson)."""
    from cosim.world.georef import write_geojson

    p = Path(out)
    if p.is_dir() or str(out).endswith(("/", "\\")):
        p = p / f"{scenario_name}_plan.geojson"
    return write_geojson(p, plan_geojson(grid, result, scenario_name))
