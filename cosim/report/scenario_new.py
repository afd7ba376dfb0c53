"""`cosim scenario new`: a scenario file from two points (and any via points) on a map with a SUMO net.

A point is ``lat,lon`` on a georeferenced map, ``x,y`` world metres with ``--xy``, or the name of a
street of the net (the middle of its longest car edge). Each is moved to the centre line of a car
lane (the lanes planner's snapping, :meth:`LaneGraph.nearest`), the start and goal headings are the
lanes' directions there, and the route is planned as `cosim run` will plan it: where the nearest
lane gives no route (a one-way street, a dead end), the lane the other way is tried. The file holds
the checkpoints in world metres, so it runs, checks and plans like any hand-written scenario.
"""

from __future__ import annotations

import itertools
import os
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim import paths
from cosim.errors import CosimError, MissingPartError
from cosim.lane_cache import cached_lane_network
from cosim.scenario import Scenario, ScenarioError, net_file_of_map, scenario_from_dict
from cosim.world.checkpoint_formats import find_street, latlon_point
from cosim.world.grid import OccupancyGrid

#: a point farther than this from every car lane is refused (m): it is not on a street of the map
MAX_MOVE_M = 25.0
#: a street is tried at the middle of this many of its car edges at most (the longest)
MAX_STREET_EDGES = 8
#: the end time written: the predicted duration times this, plus END_TIME_MARGIN_S
END_TIME_FACTOR = 2.0
END_TIME_MARGIN_S = 60.0
_NUMBER = r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*"


@dataclass
class NewScenario:
    """What `cosim scenario new` wrote: the file, the scenario, and per point where it came from."""

    path: Path
    scenario: Scenario
    notes: list[str]
    distance_m: float
    predicted_duration_s: float


def parse_point(text: str) -> tuple[float, float] | None:
    """Two numbers 'a,b' (spaces allowed), or None for anything else (a street name)."""
    m = re.fullmatch(f"({_NUMBER}),({_NUMBER})", text)
    return (float(m.group(1)), float(m.group(2))) if m else None


def resolve_map(map_ref: str) -> tuple[Path, str]:
    """(map folder, the value for the scenario's ``map``): a name under maps/ or a folder with grid.json."""
    p = Path(map_ref)
    if (p / "grid.json").is_file():
        return p.resolve(), str(p.resolve())
    if (paths.MAPS_DIR / map_ref / "grid.json").is_file():
        return paths.MAPS_DIR / map_ref, map_ref
    raise ScenarioError(f"MAP {map_ref!r}: not a map folder (no grid.json there nor in {paths.MAPS_DIR / map_ref}); "
                        "import one with `cosim import osm FILE --name NAME`")


def place_point(text: str, option: str, grid: OccupancyGrid, graph, xy_mode: bool) -> tuple[list, str]:
    """The lane snaps to try for one --from/--to/--via value (best first), and how it was read (notes).

    A street: the middle of each of its car edges, longest first. A point: the nearest car lane, then
    the nearest running the other way.
    """
    from cosim.world.polyline import point_at_fraction

    lanes = graph.lanes
    pair = parse_point(text)
    if pair is None:
        street = find_street(lanes, text, option)
        rows = sorted(((float(lanes.lane_length_m[lanes.lanes_of_edge(lanes.edge_row(e))[0]]), e)
                       for e in street.edges), reverse=True)[:MAX_STREET_EDGES]
        snaps = [graph.nearest(point_at_fraction(lanes.shape(int(lanes.lanes_of_edge(lanes.edge_row(e))[0])), 0.5))
                 for _, e in rows]
        return snaps, f"{option} {text!r}: street {street.name!r} ({len(rows)} car edges)"
    if xy_mode:
        xy = np.array(pair, float)
        how = f"{option} {text}: x, y = {pair[0]:g}, {pair[1]:g} m"
    else:
        lat, lon = pair
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ScenarioError(f"{option} {text}: not a latitude,longitude (lat -90..90, lon -180..180); "
                                "for world metres add --xy")
        xy = latlon_point(grid.georeference, lat, lon, option, grid.name)
        how = f"{option} {text}: lat, lon = {lat:g}, {lon:g} -> ({xy[0]:.2f}, {xy[1]:.2f}) m"
    if not bool(grid.contains(xy)):
        x0, y0, x1, y1 = grid.bounds_xy_m
        raise ScenarioError(f"{option} {text}: ({xy[0]:.1f}, {xy[1]:.1f}) m is outside map {grid.name!r} "
                            f"(x {x0:.0f}..{x1:.0f}, y {y0:.0f}..{y1:.0f} m)")
    near = graph.nearest(xy)
    if near is None or near.distance_m > MAX_MOVE_M:
        d = "" if near is None else f" (the nearest is {near.distance_m:.0f} m away)"
        raise ScenarioError(f"{option} {text}: ({xy[0]:.1f}, {xy[1]:.1f}) m is not within {MAX_MOVE_M:g} m of a "
                            f"car lane{d}; pick a point on a street")
    snaps = [near]
    back = graph.nearest(xy, near.heading_rad + math.pi)
    if back is not None and back.distance_m <= MAX_MOVE_M and back.lane != near.lane:
        snaps.append(back)
    return snaps, how


#: at most this many candidate combinations are planned in full (each is routed first, which is cheap)
MAX_PLANS = 6


def _first_good_plan(candidates: list[list], graph, grid: OccupancyGrid, base: Scenario, lanes):
    """The first combination of snaps (one per point) that the net routes and the planner plans on the road
    through every checkpoint, with its metrics; else a string saying why none did."""
    from cosim.guidance import plan_route

    why = "no lane of one point reaches a lane of the next (they may lie in parts of the net no road joins)"
    plans = 0
    for combo in itertools.product(*candidates):
        if any(graph.leg_edges(p, q) is None for p, q in zip(combo[:-1], combo[1:])):
            continue  # cheap: sumolib's route between consecutive points
        plans += 1
        cps = np.array([c.xy for c in combo])
        try:
            result = plan_route(grid, cps, combo[0].heading_rad, combo[-1].heading_rad, base.planner, base.vehicle,
                                lanes=lanes)
        except CosimError as e:
            why = str(e)
        else:
            m = result.metrics
            if m.on_road and not m.checkpoints_skipped:
                return combo, m
            why = "the plan leaves the road" if not m.on_road else f"the plan skips checkpoints {m.checkpoints_skipped}"
        if plans >= MAX_PLANS:
            break
    return why


def scenario_text(data: dict, notes: list[str]) -> str:
    """The scenario file: the notes as comments, then its fields (a checkpoint per line, as people write them)."""
    import json

    route = data["route"]
    lines = [f"# {n}" for n in notes]
    lines += [f"{k} = {json.dumps(data[k], ensure_ascii=False)}" for k in ("name", "description", "map")]
    lines += ["", "[route]", "checkpoints = ["]
    lines += [f"    [{x!r}, {y!r}]," for x, y in route["checkpoints"]]
    lines += ["]", f"start_heading_deg = {route['start_heading_deg']!r}   # degrees CCW from east: the lane's",
              f"end_heading_deg = {route['end_heading_deg']!r}", "", "[simulation]",
              f"end_time_s = {data['simulation']['end_time_s']!r}", ""]
    return "\n".join(lines)


def new_scenario(map_ref: str, start: str, goal: str, via: list[str], out: Path, xy_mode: bool = False,
                 name: str | None = None) -> NewScenario:
    """Write a scenario from ``start`` to ``goal`` through ``via`` on ``map_ref`` into ``out`` (see the module)."""
    from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m

    out = Path(out)
    if out.suffix != ".toml":
        raise ScenarioError(f"--out {out}: a scenario file ends in .toml")
    map_dir, map_value = resolve_map(map_ref)
    if Path(map_value).is_absolute():  # relative to the file's folder, as the scenario's paths are
        map_value = os.path.relpath(map_value, out.resolve().parent)
    grid = OccupancyGrid.load(map_dir)
    net_file = net_file_of_map(map_dir)
    if net_file is None:
        raise MissingPartError(f"map {map_dir.name!r} has no SUMO net (sumo_nets/{map_dir.name}/): `cosim scenario new` "
                               "places the checkpoints on its lanes; import the map with `cosim import osm`")
    lanes = cached_lane_network(net_file)  # the run's lane cache: the street names too, no XML parse
    base = scenario_from_dict({"name": name or out.stem, "map": map_value})
    graph = lane_graph(lanes, min_turn_radius_m(base.vehicle))
    texts = [("--from", start)] + [(f"--via[{i}]", v) for i, v in enumerate(via)] + [("--to", goal)]
    placed = [place_point(t, o, grid, graph, xy_mode) for o, t in texts]
    found = _first_good_plan([snaps for snaps, _ in placed], graph, grid, base, lanes)
    if isinstance(found, str):
        raise ScenarioError(f"no route from --from {start!r} to --to {goal!r} on the lanes of {net_file.name}: "
                            f"{found}; pick points on streets that a car can drive between")
    combo, m = found
    a, b = combo[0], combo[-1]
    cps = np.array([c.xy for c in combo])
    notes = [how for _, how in placed]
    notes += [f"{o}: lane {lanes.lane_ids[s.lane]!r} centre, moved {s.distance_m:.1f} m"
              for (o, _), s in zip(texts, combo)]
    data = {"name": base.name,
            "description": f"from {start} to {goal}" + (f" via {', '.join(via)}" if via else "")
                           + f" on {grid.name}, written by `cosim scenario new`",
            "map": map_value,
            "route": {"checkpoints": [[round(float(x), 3), round(float(y), 3)] for x, y in cps],
                      "start_heading_deg": round(math.degrees(a.heading_rad), 2),
                      "end_heading_deg": round(math.degrees(b.heading_rad), 2)},
            "simulation": {"end_time_s": float(math.ceil(END_TIME_FACTOR * m.predicted_duration_s
                                                         + END_TIME_MARGIN_S))}}
    sc = scenario_from_dict(data, where=str(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(scenario_text(data, notes))
    return NewScenario(out, sc, notes, m.distance_m, m.predicted_duration_s)
