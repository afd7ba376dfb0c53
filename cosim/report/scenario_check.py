"""`cosim check`: validate a scenario and everything it points to, summarise it; resolve its route.

A scenario that loads (cosim.scenario validates fields and types) can still point
at things that do not work: a map folder that is missing, a checkpoint off the
road, a pedestrian outside the map, a SUMO net or an FMU that is not there. The
check collects every such problem (errors and warnings, each naming the file,
the field and the fix) instead of stopping at the first.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from cosim import paths
from cosim.errors import CosimError, MissingPartError, missing_package
from cosim.scenario import (Scenario, ScenarioError, VehicleConfig, load_scenario, resolve_map_dir,
                            resolve_net_file, resolve_scenario_path)
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.polyline import polyline_length
from cosim.world.sumo_material import load_sumo_material

#: Third-party packages a run imports only when it gets to them (the others load with cosim itself):
#: import name -> (package to install, what needs it).
RUN_PACKAGES: dict[str, tuple[str, str]] = {
    "fmpy": ("fmpy", "the vehicle FMU"),
    "libsumo": ("libsumo", "SUMO traffic"),
    "zenoh": ("eclipse-zenoh", "the Zenoh transport"),
    "tomli_w": ("tomli-w", "the run folder's scenario.toml"),
    "tqdm": ("tqdm", "the progress bar"),
    "matplotlib": ("matplotlib", "the run's plots"),
    "imageio": ("imageio", "the run's animation"),
}

#: Checks a scenario's vehicle (FMU file or sources, variable map); returns a one-line status or
#: raises a CosimError naming the problem. The vehicle part provides it (cosim.vehicle.check_vehicle);
#: the CLI passes it in, since this module may not import the vehicle part.
VehicleCheck = Callable[[VehicleConfig, Path], str]


@dataclass
class CheckReport:
    """What `cosim check` found. ``ok`` when there are no errors (warnings are allowed)."""

    scenario: Scenario
    where: str
    grid: OccupancyGrid | None = None
    map_dir: Path | None = None
    net_file: Path | None = None
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    summary: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors


def load_map_of(sc: Scenario, scenario_dir: Path | None, where: str) -> tuple[Path, OccupancyGrid]:
    """The scenario's map folder and grid; a missing or broken folder is a ScenarioError naming ``where``
    (the scenario file) and the folder. ``scenario_dir``: the scenario's folder."""
    try:
        map_dir = resolve_map_dir(sc, scenario_dir)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    try:
        return map_dir, OccupancyGrid.load(map_dir)
    except (OSError, ValueError, KeyError) as e:
        raise ScenarioError(f"{where}: map: {sc.map!r} -> {map_dir} does not load: {e}") from None


def resolve_scenario_route(sc: Scenario, scenario_dir: Path | None, grid: OccupancyGrid | None = None,
                           lanes=None) -> Scenario:
    """The scenario with its route in world metres and both headings (cosim.guidance.route_points), ready
    to plan, check or run. What `cosim run`, `plan`, `check` and `show` call once the scenario is loaded.

    ``grid`` (for its georeference) and ``lanes`` (a LaneNetwork) are read from the scenario's map and
    net when not given and needed. A route already resolved (world metres, both headings) comes back
    unchanged, so a scenario written that way keeps its run id. Errors name the field (ScenarioError).
    """
    import dataclasses
    import json

    from cosim.guidance.route_points import resolve_route, route_needs_lanes
    from cosim.world.checkpoint_formats import CheckpointFormatError

    if sc.route.resolved:
        return sc
    georef = grid.georeference if grid is not None else None
    map_name = grid.name if grid is not None else Path(sc.map).name
    if grid is None:
        try:
            meta = json.loads((resolve_map_dir(sc, scenario_dir) / "grid.json").read_text())
            georef, map_name = meta.get("georeference"), meta.get("name", map_name)
        except (ScenarioError, OSError, ValueError):
            georef = None
    if lanes is None and route_needs_lanes(sc.route):
        net = resolve_net_file(sc, scenario_dir)
        if net is not None:
            from cosim.lane_cache import cached_lane_network
            lanes = cached_lane_network(net)
    try:
        route = resolve_route(sc.route, georef, lanes, sc.vehicle, map_name)
    except CheckpointFormatError as e:
        raise ScenarioError(str(e)) from None
    return dataclasses.replace(sc, route=route)


def route_length_m(checkpoints_xy_m: np.ndarray) -> float:
    """Straight-line length through the checkpoints (m)."""
    cps = np.asarray(checkpoints_xy_m, dtype=float).reshape(-1, 2)
    return polyline_length(cps)


def nearest_cell_xy(grid: OccupancyGrid, xy: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The centre of the cell of ``mask`` (H x W bool) nearest to ``xy`` and its distance, or None if there is none."""
    rc = np.argwhere(mask)
    if len(rc) == 0:
        return None
    cells_xy = grid.cell_to_world(rc)
    d2 = np.sum((cells_xy - np.asarray(xy, dtype=float)) ** 2, axis=1)
    i = int(np.argmin(d2))
    return cells_xy[i], math.sqrt(float(d2[i]))


def road_clearance_m(grid: OccupancyGrid) -> np.ndarray:
    """Per-cell distance (m) from a drivable cell's centre to the nearest off-road cell (0 off-road)."""
    drivable = grid.drivable().astype(np.uint8)
    # cells beyond the border count as off-road: pad with a ring of zeros
    padded = np.pad(drivable, 1)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return dist * grid.resolution_m


#: on an imported (tiled) map, a checkpoint's road clearance and the nearest road point are looked for
#: this far around it (m): the map is never read whole
CHECK_WINDOW_MARGIN_M = 100.0


def _clearance_near(grid: OccupancyGrid, xy: np.ndarray) -> tuple[OccupancyGrid, np.ndarray | None]:
    """(the window of a tiled map around ``xy``, its road clearance; None if the window is empty)."""
    area = grid.around(np.asarray(xy, float), CHECK_WINDOW_MARGIN_M)
    if area.width == 0 or area.height == 0:
        return area, None
    return area, road_clearance_m(area)


def _fmt(xy) -> str:
    return f"({float(xy[0]):.2f}, {float(xy[1]):.2f})"


def lane_centre_fix(graph, xy: np.ndarray, heading_rad: float | None = None) -> str:
    """'nearest lane centre at (x, y), heading h deg (lane ID, d m away)': where to move a checkpoint."""
    hit = graph.nearest(np.asarray(xy, float), heading_rad)
    if hit is None:
        return "no car lane runs that way on the map"
    return (f"nearest lane centre at {_fmt(hit.xy)}, heading {math.degrees(hit.heading_rad):.0f} deg "
            f"(lane {graph.lanes.lane_ids[hit.lane]!r}, {hit.distance_m:.1f} m away)")


def _placed_only(sc: Scenario, grid: OccupancyGrid, lanes) -> Scenario | None:
    """The scenario with its checkpoints in world metres and no heading checked (headings 0), or None
    when a checkpoint cannot even be placed."""
    import dataclasses

    from cosim.guidance.route_points import checkpoint_xy
    from cosim.scenario import RouteConfig

    try:
        xy = [checkpoint_xy(cp, i, grid.georeference, lanes, grid.name) for i, cp in enumerate(sc.route.checkpoints)]
    except CosimError:
        return None
    route = RouteConfig(checkpoints=[(float(p[0]), float(p[1])) for p, _ in xy], start_heading_deg=0.0,
                        end_heading_deg=0.0)
    return dataclasses.replace(sc, route=route)


def _check_route(sc: Scenario, grid: OccupancyGrid, rep: CheckReport, graph=None, headings: bool = True) -> None:
    """Every checkpoint on the map and on the road; ``graph`` (the lanes planner's LaneGraph, maps with a
    net) names the lane centre to move one to. ``headings``: also look along the start and goal headings."""
    where = rep.where
    cps = np.asarray(sc.route.checkpoints, dtype=float).reshape(-1, 2)
    if len(cps) < 2:
        rep.errors.append(f"{where}: route.checkpoints: needs at least two points (start and goal) in world "
                          f"metres, got {len(cps)}")
        return
    codes = grid.lookup(cps)
    inside = grid.contains(cps)
    forbidden = sc.planner.forbidden_distance_m
    if forbidden is None:
        forbidden = 0.5 * sc.vehicle.width_m + sc.planner.position_margin_m
    whole = None if grid.tiled else road_clearance_m(grid)
    for i, (xy, code, on_map) in enumerate(zip(cps, codes, inside)):
        area, clearance = (grid, whole) if whole is not None else _clearance_near(grid, xy)
        if not on_map or code == Code.OFF_ROAD:
            if graph is not None:
                hint = f"; {lane_centre_fix(graph, xy)}"
            elif clearance is None:
                hint = "; the map is farther than " + f"{CHECK_WINDOW_MARGIN_M:.0f} m"
            else:
                near = nearest_cell_xy(area, xy, clearance >= forbidden)  # inside the road, not at its edge
                hint = (f"; nearest road point clear of the edge {_fmt(near[0])}, {near[1]:.2f} m away" if near
                        else "; the map has no road wide enough for the car")
            what = "outside the map" if not on_map else "off the road (code 0)"
            rep.errors.append(f"{where}: route.checkpoints[{i}] {_fmt(xy)} is {what}{hint}")
            continue
        r, c = area.world_to_cell(xy)
        if clearance[r, c] < forbidden:
            rep.warnings.append(
                f"{where}: route.checkpoints[{i}] {_fmt(xy)} is {clearance[r, c]:.2f} m from the road edge, closer "
                f"than the planner's forbidden distance {forbidden:.2f} m; the planner will snap or drop it")
    if not headings:
        return
    _check_heading(grid, cps[0], sc.route.start_heading_deg, 1.0, "start_heading_deg", rep)
    _check_heading(grid, cps[-1], sc.route.end_heading_deg, -1.0, "end_heading_deg", rep)
    if len(cps) and np.linalg.norm(cps[0] - cps[-1]) < 1e-9 and len(cps) == 2:
        rep.errors.append(f"{where}: route.checkpoints: start and goal are the same point")
    names = {int(c): Code(int(c)).name.lower() if int(c) in Code._value2member_map_ else str(int(c)) for c in codes}
    rep.summary.append(
        f"route:     {len(cps)} checkpoints, {route_length_m(cps):.1f} m straight-line; start heading "
        f"{sc.route.start_heading_deg:g} deg, end heading {sc.route.end_heading_deg:g} deg; cells under them: "
        + ", ".join(names[int(c)] for c in codes))


#: A start (goal) heading should have this much road ahead of the start (behind the goal).
HEADING_ROAD_AHEAD_M = 8.0


def _check_heading(grid: OccupancyGrid, xy: np.ndarray, heading_deg: float, sign: float, field_name: str,
                   rep: CheckReport) -> None:
    """Warn when the road ends within a few metres along a start heading (or before a goal heading)."""
    if grid.lookup(xy) == Code.OFF_ROAD:
        return  # already an error
    u = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    d = np.arange(grid.resolution_m, HEADING_ROAD_AHEAD_M + 1e-9, grid.resolution_m)
    off = grid.lookup(xy + sign * d[:, None] * u) == Code.OFF_ROAD
    if off.any():
        where = "ahead of the start" if sign > 0 else "behind the goal"
        rep.warnings.append(
            f"{rep.where}: route.{field_name} = {heading_deg:g} deg: the road ends {d[int(np.argmax(off))]:.1f} m "
            f"{where}; give the heading along the road there (degrees CCW from east)")


def _check_events(sc: Scenario, grid: OccupancyGrid, rep: CheckReport) -> None:
    where, ev = rep.where, sc.events
    for i, p in enumerate(ev.pedestrians):
        if not bool(grid.contains(np.asarray(p.start, dtype=float))):
            rep.errors.append(f"{where}: events.pedestrians[{i}].start {_fmt(p.start)} is outside the map "
                              f"(x {grid.bounds_xy_m[0]:.1f}..{grid.bounds_xy_m[2]:.1f}, "
                              f"y {grid.bounds_xy_m[1]:.1f}..{grid.bounds_xy_m[3]:.1f} m)")
        else:
            a = p.heading_rad
            end = np.asarray(p.start, dtype=float) + p.distance_m * np.array([math.cos(a), math.sin(a)])
            if not bool(grid.contains(end)):
                rep.warnings.append(f"{where}: events.pedestrians[{i}] walks off the map (ends at {_fmt(end)})")
    for i, k in enumerate(ev.kidnap):
        to = np.asarray(k.to, dtype=float)
        if not bool(grid.contains(to)) or grid.lookup(to) == Code.OFF_ROAD:
            rep.errors.append(f"{where}: events.kidnap[{i}].to {_fmt(k.to)} is not on a road of the map")
        if k.time_s >= sc.simulation.end_time_s:
            rep.warnings.append(f"{where}: events.kidnap[{i}].time_s {k.time_s:g} s is after simulation.end_time_s")
    for i, w in enumerate(ev.wet_road):
        if w.end_time_s <= w.start_time_s:
            rep.errors.append(f"{where}: events.wet_road[{i}]: end_time_s must be after start_time_s")
    x0, y0, x1, y1 = grid.bounds_xy_m
    for i, poly in enumerate(ev.gps_breakup_zones):
        p = np.asarray(poly, dtype=float).reshape(-1, 2)
        if len(p) < 3:
            rep.errors.append(f"{where}: events.gps_breakup_zones[{i}]: a polygon needs at least 3 points")
        elif not np.any((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)):
            rep.warnings.append(f"{where}: events.gps_breakup_zones[{i}] lies entirely outside the map")
    map_breakups = sum(1 for z in grid.zones if z.code == Code.GPS_BREAKUP)
    parts = [f"{len(ev.pedestrians)} scripted pedestrians",
             f"GPS breakup zones {map_breakups} in the map + {len(ev.gps_breakup_zones)} extra",
             f"random breakup p={ev.random_breakup_probability:g}/tick",
             f"{len(ev.wet_road)} wet-road spells", f"{len(ev.kidnap)} kidnaps",
             f"speed limit {ev.speed_limit_kmh:g} km/h"]
    rep.summary.append("events:    " + ", ".join(parts))


def missing_net_message(sc: Scenario, map_dir: Path | None) -> str:
    """What to say when a scenario's map has no SUMO net: where it was looked for and how to build it."""
    map_name = map_dir.name if map_dir is not None else Path(sc.map).name
    looked = [paths.SUMO_NETS_DIR / map_name / f"{map_name}.net.xml"]
    if map_dir is not None and map_dir.resolve().parent.parent / "sumo_nets" != paths.SUMO_NETS_DIR:
        looked.insert(0, map_dir.resolve().parent.parent / "sumo_nets" / map_name / f"{map_name}.net.xml")
    how = f"`cosim import drawing {map_dir or 'maps/' + map_name} --name {map_name}`"
    if map_dir is not None and not (map_dir / "drawing.json").is_file():
        how = f"`cosim import osm FILE --name {map_name}` (or `cosim import drawing DIR --name {map_name}`)"
    return (f"map {map_name!r} has no SUMO net ({' nor '.join(str(p) for p in looked)} found); "
            f"build it with {how}")


def require_net_file(sc: Scenario, scenario_dir: Path | None, where: str) -> Path:
    """The scenario's SUMO net; a map without one is a MissingPartError saying how to build it.

    `cosim run` calls it before any work: SUMO is the world (lights, traffic, persons), and a run
    without it would quietly drive an empty map.
    """
    net = resolve_net_file(sc, scenario_dir)
    if net is None:
        try:
            map_dir = resolve_map_dir(sc, scenario_dir)
        except ScenarioError:
            map_dir = None
        raise MissingPartError(f"{where}: {missing_net_message(sc, map_dir)}")
    return net


def _check_lanes(sc: Scenario, graph, rep: CheckReport) -> None:
    """Each checkpoint within the planner's snapping distance of a car lane, and the start and goal headed
    along the lane they stand in: the errors name the lane centre to move to and its heading."""
    from cosim.guidance.lane_route import SNAP_HEADING_TOLERANCE_RAD, SNAP_MAX_DISTANCE_M

    cps = np.asarray(sc.route.checkpoints, dtype=float).reshape(-1, 2)
    last = len(cps) - 1
    for i, xy in enumerate(cps):
        near = graph.nearest(xy)
        if near.distance_m > SNAP_MAX_DISTANCE_M:
            rep.errors.append(f"{rep.where}: route.checkpoints[{i}] {_fmt(xy)} is {near.distance_m:.1f} m from "
                              f"every car lane, farther than the {SNAP_MAX_DISTANCE_M:g} m the planner snaps: "
                              f"{lane_centre_fix(graph, xy)}")
            continue
        if i not in (0, last):
            continue
        name = "start_heading_deg" if i == 0 else "end_heading_deg"
        heading_deg = sc.route.start_heading_deg if i == 0 else sc.route.end_heading_deg
        h = math.radians(heading_deg)
        fits = graph.nearest(xy, h)
        # against: it stands in a lane running the other way, clearly nearer to it than to one that fits
        # (a point on the line between two opposite lanes may take either)
        half_width = 0.5 * float(graph.lanes.lane_width_m[near.lane])
        against = (math.cos(h - near.heading_rad) < math.cos(SNAP_HEADING_TOLERANCE_RAD)
                   and near.distance_m <= half_width
                   and (fits is None or fits.distance_m - near.distance_m > half_width))
        if against or fits is None or fits.distance_m > SNAP_MAX_DISTANCE_M:
            other = (f"; to drive {heading_deg:g} deg: lane centre at {_fmt(fits.xy)}, heading "
                     f"{math.degrees(fits.heading_rad):.0f} deg (lane {graph.lanes.lane_ids[fits.lane]!r})"
                     if fits is not None and fits.distance_m <= SNAP_MAX_DISTANCE_M else "")
            rep.errors.append(
                f"{rep.where}: route.{name} = {heading_deg:g} deg is against the direction of lane "
                f"{graph.lanes.lane_ids[near.lane]!r} at checkpoint {i} ({math.degrees(near.heading_rad):.0f} deg): "
                f"{lane_centre_fix(graph, xy)} (or leave the heading out: it is then the lane's){other}")


def _check_plan(sc: Scenario, grid: OccupancyGrid, rep: CheckReport, lanes=None) -> None:
    """Plan the route as `cosim run` will: an unreachable checkpoint or a path off the road is an error
    here, not at run time."""
    from cosim.guidance import plan_route

    try:
        result = plan_route(grid, np.asarray(sc.route.checkpoints, dtype=float).reshape(-1, 2),
                            sc.route.start_heading_rad, sc.route.end_heading_rad, sc.planner, sc.vehicle,
                            lanes=lanes)
    except CosimError as e:  # PlanningError, or planner settings it refuses
        rep.errors.append(f"{rep.where}: route.checkpoints: {e}")
        return
    m = result.metrics
    for w in result.warnings:
        rep.warnings.append(f"{rep.where}: plan: {w}")
    rep.summary.append(f"plan:      {m.distance_m:.1f} m, predicted {m.predicted_duration_s:.1f} s at "
                       f"{m.mean_velocity_kmh:.1f} km/h mean, on road: {'yes' if m.on_road else 'NO'}"
                       + (f", checkpoints skipped: {list(m.checkpoints_skipped)}" if m.checkpoints_skipped else ""))
    if not m.on_road:
        rep.errors.append(f"{rep.where}: plan: the planned path is not on the road{_where_off_road(sc, grid, result)}: "
                          + ("the car lanes there run closer to the road's edge than the car needs (a road drawn "
                             "narrower than the car, or lanes outside the road): widen the road in the map's source "
                             "and re-import the map, or choose a route that avoids it" if lanes is not None
                             else "move the checkpoints to the middle of the road, away from its edges"))


def _where_off_road(sc: Scenario, grid: OccupancyGrid, result) -> str:
    """'; it first leaves the road at ...' or '; it first comes 0.80 m from the road's edge at ..., where the car
    needs 0.95 m (...)': the first sample of a path the planner found off the road, and why."""
    from cosim.guidance import forbidden_distance_m

    xy, s_m = result.path.xy, result.path.s_m
    off = np.flatnonzero(grid.lookup(xy) == Code.OFF_ROAD)
    if len(off):
        return f"; it first leaves the road at {_fmt(xy[off[0]])}, {s_m[off[0]]:.1f} m along it"
    need = forbidden_distance_m(sc.planner, sc.vehicle)
    near = grid.around(xy, need + 2.0)  # the path's box: what the clearance needs, not the whole map
    rc = np.clip(near.world_to_cell(xy), 0, np.array(near.shape) - 1)
    clear = road_clearance_m(near)[rc[:, 0], rc[:, 1]]
    close = np.flatnonzero(clear < need - 1e-6)
    if not len(close):
        return f"; it passes closer to the road's edge than the {need:.2f} m the car needs"
    i = int(close[0])
    why = ("planner.forbidden_distance_m" if sc.planner.forbidden_distance_m is not None else
           f"half its width {0.5 * sc.vehicle.width_m:.2f} m + planner.position_margin_m "
           f"{sc.planner.position_margin_m:.2f} m")
    return (f"; it first comes {clear[i]:.2f} m from the road's edge at {_fmt(xy[i])}, {s_m[i]:.1f} m along it, "
            f"where the car needs {need:.2f} m ({why}; narrowest {clear.min():.2f} m)")


def _check_files(sc: Scenario, scenario_dir: Path, rep: CheckReport, vehicle_check: VehicleCheck | None) -> None:
    where = rep.where
    base = scenario_dir
    net = resolve_net_file(sc, scenario_dir)
    rep.net_file = net
    map_name = Path(sc.map).name
    material = None
    if net is None:
        rep.errors.append(f"{where}: {missing_net_message(sc, rep.map_dir)}")
    else:
        try:  # the map's own route and additional files: the check the run makes when it loads the world
            material = load_sumo_material(net)
        except CosimError as e:
            rep.errors.append(f"{where}: map {map_name!r}: {e}")
    if net is not None and rep.grid is not None:
        unlinked = [z.name for z in rep.grid.zones if z.code == Code.TRAFFIC_LIGHT and not z.tls_id]
        if unlinked:
            rep.warnings.append(
                f"{where}: map {map_name!r}: light zone(s) {', '.join(unlinked)} are not linked to a SUMO traffic "
                f"light (grid.json zones have no tls_id); rebuild the map and its net together")
    if sc.traffic.route_file:
        rf = base / sc.traffic.route_file
        if not rf.is_file():
            rep.errors.append(f"{where}: traffic.route_file: {rf} not found (paths are relative to the scenario file)")
    if sc.transport.zenoh_config:
        zc = base / sc.transport.zenoh_config
        if not zc.is_file():
            rep.errors.append(f"{where}: transport.zenoh_config: {zc} not found (relative to the scenario file)")

    if vehicle_check is None:
        fmu_state = "not checked"
    else:
        try:
            fmu_state = vehicle_check(sc.vehicle, base)
        except CosimError as e:
            rep.errors.append(f"{where}: vehicle.fmu: {e}")
            fmu_state = "failed the check"
    t = sc.traffic
    rep.summary.append(f"traffic:   {t.vehicles_per_hour:g} vehicles/h, {t.persons_per_hour:g} persons/h"
                       + (f", route file {t.route_file}" if t.route_file else "")
                       + f"; SUMO net: {net if net else 'missing'}"
                       + (f"; the map's SUMO material: {len(material.route_files)} route file(s), "
                          f"{len(material.additional_files)} additional file(s)" if material is not None else ""))
    v = sc.vehicle
    rep.summary.append(f"vehicle:   FMU {v.fmu} (FMI {v.fmi_version}): {fmu_state}")
    rep.summary.append(f"           max {v.max_speed_kmh:g} km/h, energy {v.energy_J:g} J, "
                       f"collision threshold {v.collision_threshold_m:g} m")
    rep.summary.append(f"control:   planner {sc.planner.mode}/{sc.planner.loss}, controller {sc.controller.kind}, "
                       f"filter {sc.navigation.filter}")
    s = sc.simulation
    rep.summary.append(f"run:       dt {s.dt_s:g} s, end {s.end_time_s:g} s, seed {s.seed}; transport "
                       f"{sc.transport.kind}" + (f" at {sc.transport.endpoint}" if sc.transport.kind == "zenoh" else ""))


def _check_packages(sc: Scenario, rep: CheckReport) -> None:
    """Every third-party package the run will import is there (the Zenoh one only for a Zenoh run)."""
    for module, (package, needed_for) in RUN_PACKAGES.items():
        if module == "zenoh" and sc.transport.kind != "zenoh":
            continue
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):  # ValueError: a module left half-imported (or blocked) in sys.modules
            found = False
        if not found:
            rep.errors.append(f"{rep.where}: {missing_package(package, needed_for)}")


def describe_grid(grid: OccupancyGrid, map_dir: Path | None = None) -> str:
    w_m, h_m = grid.extent_m
    kinds: dict[str, int] = {}
    for z in grid.zones:
        name = Code(z.code).name.lower() if z.code in Code._value2member_map_ else str(z.code)
        kinds[name] = kinds.get(name, 0) + 1
    zones = ", ".join(f"{n} {c}" for n, c in kinds.items()) or "none"
    return (f"map:       {grid.name or '?'}" + (f" ({map_dir})" if map_dir else "")
            + f": {w_m:.1f} m x {h_m:.1f} m, {grid.width} x {grid.height} cells at {grid.resolution_m:.4g} m; "
            f"zones: {zones}; georeference: {'yes' if grid.georeference else 'no'}")


def _lanes_of(sc: Scenario, scenario_dir: Path, rep: CheckReport):
    """(LaneNetwork, LaneGraph) of the scenario's net when the planner plans on lanes; (None, None) else."""
    from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m
    from cosim.guidance.planner import wants_lanes
    from cosim.lane_cache import cached_lane_network

    net = resolve_net_file(sc, scenario_dir)
    if net is None or not wants_lanes(sc.planner):
        return None, None
    try:
        lanes = cached_lane_network(net)
    except CosimError as e:
        rep.errors.append(f"{rep.where}: {e}")
        return None, None
    return lanes, lane_graph(lanes, min_turn_radius_m(sc.vehicle))


def check_scenario(path: str | Path, vehicle_check: VehicleCheck | None = None) -> CheckReport:
    """Load a scenario and check everything it refers to. Raises ScenarioError when it cannot even load.

    ``vehicle_check`` checks the FMU (see :data:`VehicleCheck`); without it the FMU is not checked.
    """
    scenario_file = resolve_scenario_path(path)
    sc = load_scenario(scenario_file)
    scenario_dir = scenario_file.parent
    rep = CheckReport(scenario=sc, where=str(scenario_file))
    rep.summary.append(f"scenario:  {sc.name} ({rep.where})" + (f": {sc.description}" if sc.description else ""))
    try:
        rep.map_dir, rep.grid = load_map_of(sc, scenario_dir, rep.where)
    except ScenarioError as e:
        rep.errors.append(str(e))
    if rep.grid is not None:
        rep.summary.append(describe_grid(rep.grid, rep.map_dir))
        n_errors = len(rep.errors)
        lanes, graph = _lanes_of(sc, scenario_dir, rep)
        try:
            sc = rep.scenario = resolve_scenario_route(sc, scenario_dir, grid=rep.grid, lanes=lanes)
        except ScenarioError as e:
            # a heading the lanes cannot give, at a checkpoint off the road: the place is the error to show
            placed = _placed_only(sc, rep.grid, lanes)
            if placed is not None:
                _check_route(placed, rep.grid, rep, graph, headings=False)
            if len(rep.errors) == n_errors:
                rep.errors.append(f"{rep.where}: {e}")
        else:
            _check_route(sc, rep.grid, rep, graph)
            if graph is not None and len(rep.errors) == n_errors:
                _check_lanes(sc, graph, rep)
            if len(rep.errors) == n_errors:  # checkpoints on the road: can the planner join them?
                _check_plan(sc, rep.grid, rep, lanes)
        _check_events(sc, rep.grid, rep)
    _check_files(sc, scenario_dir, rep, vehicle_check)
    _check_packages(sc, rep)
    if sc.simulation.end_time_s < sc.simulation.dt_s:
        rep.errors.append(f"{rep.where}: simulation.end_time_s must be at least one step (dt_s)")
    return rep
