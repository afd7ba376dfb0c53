"""`cosim show`: a map or a scenario as a picture a person can read (cosim.report.map_render draws it).

A scenario's picture is cropped to its planned route; `--around X,Y --radius R` crops any map. On a
map with a SUMO net the lanes get direction arrows and the streets their names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim import paths
from cosim.errors import CosimError
from cosim.lane_cache import cached_lane_network
from cosim.report.scenario_check import load_map_of, resolve_scenario_route
from cosim.scenario import Scenario, ScenarioError, load_scenario, net_file_of_map, resolve_scenario_path
from cosim.world.checkpoint_formats import street_names
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import LaneNetwork
from cosim.world.polyline import polyline_length


def resolve_show_target(target: str) -> tuple[OccupancyGrid, Scenario | None, Path]:
    """A map (folder with grid.json, or a name under maps/) or a scenario -> (grid, scenario or None, map dir)."""
    p = Path(target)
    for cand in (p, paths.MAPS_DIR / target):
        if cand.is_dir() and (cand / "grid.json").is_file():
            try:
                return OccupancyGrid.load(cand), None, cand
            except (OSError, ValueError, KeyError) as e:
                raise ScenarioError(f"map {cand}: does not load: {e}") from None
    if p.suffix == ".toml" or p.is_file() or (paths.SCENARIOS_DIR / f"{target}.toml").is_file() \
            or (paths.SCENARIOS_DIR / target).is_file():
        scenario_file = resolve_scenario_path(target)
        sc = load_scenario(scenario_file)
        map_dir, grid = load_map_of(sc, scenario_file.parent, str(scenario_file))
        return grid, sc, map_dir
    raise ScenarioError(f"{target}: neither a map (a folder with grid.json, or a name under {paths.MAPS_DIR}) "
                        f"nor a scenario file (looked in . and {paths.SCENARIOS_DIR})")


@dataclass
class ShowResult:
    """What `cosim show` drew."""

    path: Path
    grid: OccupancyGrid
    scenario: Scenario | None
    size_px: tuple[int, int]
    window_xy_m: tuple[float, float, float, float] | None
    has_net: bool
    warnings: list[str] = field(default_factory=list)


#: a scenario's picture shows its route and this much around it (m), at least
SHOW_ROUTE_MARGIN_M = 30.0


def _street_labels(lanes: LaneNetwork, window) -> list[tuple[str, np.ndarray]]:
    """One label per street: the middle of its longest car edge inside the window."""
    from cosim.world.polyline import point_at_fraction

    out = []
    for name, edges in sorted(street_names(lanes).items()):
        mids = []
        for e in edges:
            shape = lanes.shape(int(lanes.lanes_of_edge(lanes.edge_row(e))[0]))
            mids.append((polyline_length(shape), point_at_fraction(shape, 0.5)))
        for _, mid in sorted(mids, key=lambda t: -t[0]):
            if window is None or (window[0] <= mid[0] <= window[2] and window[1] <= mid[1] <= window[3]):
                out.append((name, mid))
                break
    return out


def picture_grid(grid: OccupancyGrid, window: tuple[float, float, float, float] | None
                 ) -> tuple[OccupancyGrid, tuple[float, float, float, float] | None]:
    """(grid to draw, window left to crop): a part of an imported map too large to read whole (above
    :data:`~cosim.world.grid_tiles.WHOLE_READ_LIMIT_CELLS`) is drawn from its overview, read band by band."""
    from cosim.report.map_render import MAX_IMAGE_SIDE_PX
    from cosim.world import grid_tiles

    if not grid.tiled:
        return grid, window
    r0, r1, c0, c1 = grid.window_cells(*window) if window is not None else (0, grid.height, 0, grid.width)
    if (r1 - r0) * (c1 - c0) <= grid_tiles.WHOLE_READ_LIMIT_CELLS:
        return grid, window
    return grid.overview(MAX_IMAGE_SIDE_PX, window), None


def parse_around(around: str, radius_m: float | None) -> tuple[float, float, float, float]:
    """`--around X,Y --radius R` as a window (xmin, ymin, xmax, ymax) in world metres."""
    try:
        x, y = (float(v) for v in around.split(","))
    except ValueError:
        raise ScenarioError(f"--around {around!r}: give the centre as X,Y in world metres, e.g. --around 120,80") from None
    if radius_m is None or not radius_m > 0:
        raise ScenarioError("--around needs --radius R (metres, > 0): the picture shows X-R..X+R, Y-R..Y+R")
    return x - radius_m, y - radius_m, x + radius_m, y + radius_m


def show(target: str, out: str | Path, around: str | None = None, radius_m: float | None = None) -> ShowResult:
    """Draw ``target`` (a map or a scenario) into ``out`` (PNG): see cosim.report.map_render.render_map.

    A scenario's picture is cropped to its planned route (and SHOW_ROUTE_MARGIN_M around it); ``around``
    with ``radius_m`` crops to a square around a point instead.
    """
    from cosim.report.map_render import render_map, write_png

    grid, sc, map_dir = resolve_show_target(target)
    warnings: list[str] = []
    net = net_file_of_map(map_dir)
    lanes = cached_lane_network(net) if net is not None else None  # the run's lane cache: no XML parse
    window = parse_around(around, radius_m) if around is not None else None
    if around is None and radius_m is not None:
        raise ScenarioError("--radius needs --around X,Y (the centre, world metres)")
    kwargs: dict = {}
    if sc is not None:
        scenario_file = resolve_scenario_path(target)
        sc = resolve_scenario_route(sc, scenario_file.parent, grid=grid, lanes=lanes)
        cps = np.asarray(sc.route.checkpoints, dtype=float).reshape(-1, 2)
        path = None
        try:
            from cosim.guidance import plan_route
            from cosim.guidance.planner import wants_lanes

            path = plan_route(grid, cps, sc.route.start_heading_rad, sc.route.end_heading_rad, sc.planner,
                              sc.vehicle, lanes=lanes if wants_lanes(sc.planner) else None).path.xy
        except CosimError as e:
            warnings.append(f"the route does not plan ({e}); the picture shows the checkpoints only")
        if window is None and len(cps):
            pts = cps if path is None else np.vstack([cps, path])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            margin = max(SHOW_ROUTE_MARGIN_M, 0.1 * float(np.max(hi - lo)))
            window = (lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin)
        kwargs = dict(
            checkpoints_xy_m=cps, path_xy_m=path,
            start_heading_deg=sc.route.start_heading_deg, end_heading_deg=sc.route.end_heading_deg,
            pedestrians_xy_m=np.asarray([p.start for p in sc.events.pedestrians], dtype=float).reshape(-1, 2),
            extra_breakups_xy_m=[np.asarray(z, dtype=float) for z in sc.events.gps_breakup_zones])
    title = f"map {grid.name}" + (f", scenario {sc.name}" if sc is not None else "")
    drawn, drawn_window = picture_grid(grid, window)
    if drawn is not grid:
        warnings.append(f"the picture is an overview: {drawn.resolution_m:.2f} m a cell (the map's "
                        f"{grid.resolution_m:g} m in blocks, each drawn with its largest code); "
                        "--around X,Y --radius R shows the cells themselves")
    try:
        img = render_map(drawn, window_xy_m=drawn_window, lanes=lanes,
                         street_labels=_street_labels(lanes, window) if lanes is not None else None,
                         title=title, **kwargs)
        path_out = write_png(out, img)
    except ValueError as e:
        raise ScenarioError(f"{'--out' if 'PNG' in str(e) else '--around'}: {e}") from None
    return ShowResult(path_out, grid, sc, (img.shape[1], img.shape[0]), window, net is not None, warnings)
