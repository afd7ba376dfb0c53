"""``cosim import drawing``: a drawn map (``drawing.json`` + image) -> its grid and a SUMO net.

The grid is the drawing's own raster (cosim.world.drawn); the net comes from the road region's
centre lines (road_skeleton), with the drawing's crossings, lights, stop signs and speed zones
placed on them (road_marks), written as plain XML and built by netconvert (road_plain_xml). The
grid's light zones are then linked to the net's signals, and the lane coverage measured.
Built aside and published like every import (import_staging). The side of the road is chosen as
every import chooses it (:mod:`.traffic_side`): the flag, else the drawing's location when it is
georeferenced (right-hand when it has no location); a left-hand net is netconvert's ``--lefthand``.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim import paths
from cosim.world.codes import Code
from cosim.world.drawn import DRAWING_JSON, Drawing, load_drawing, rasterise_drawing
from cosim.world.grid import OccupancyGrid
from cosim.world.import_staging import ImportTargets, StagedBuild, record_lint, staged_build
from cosim.world.net_lanes import read_net
from cosim.world.net_quality import NetLint, lane_coverage, lanes_on_road
from cosim.world.road_graph import RoadGraph
from cosim.world.road_marks import place_marks
from cosim.world.road_plain_xml import NETCONVERT_PLAIN_OPTIONS, link_light_zones, write_plain_xml
from cosim.world.road_skeleton import road_graph_from_mask
from cosim.world.sumo_tools import run_netconvert
from cosim.world.traffic_side import TrafficSide, choose_traffic_side, georeferenced_box


@dataclass
class DrawingImportResult:
    """What :func:`import_drawing` built, with its figures (the lines ``cosim import drawing`` prints)."""

    name: str
    net_file: Path
    map_dir: Path
    grid: OccupancyGrid
    lint: NetLint
    lane_coverage: float
    lane_surface_coverage: float
    lanes_on_road: float
    graph_nodes: int
    graph_roads: int
    netconvert_s: float
    total_s: float
    traffic_side: TrafficSide | None = None

    def report_lines(self) -> list[str]:
        g = self.grid
        lights = [z for z in g.zones if z.code == Code.TRAFFIC_LIGHT]
        return [
            f"grid: {self.map_dir}  {g.width} x {g.height} cells at {g.resolution_m} m, {len(g.zones)} zones",
            f"net:  {self.net_file}  ({self.graph_nodes} nodes, {self.graph_roads} two-way roads; "
            f"netconvert {self.netconvert_s:.2f} s)",
            *([self.traffic_side.report_line()] if self.traffic_side else []),
            "light zones: " + (", ".join(f"{z.name} -> {z.tls_id}:{z.link_index}" for z in lights) or "none"),
            f"lane coverage: {100 * self.lane_coverage:.1f} % of road cells within a lane width of a lane centre "
            f"({100 * self.lane_surface_coverage:.1f} % on a lane's surface); "
            f"{100 * self.lanes_on_road:.1f} % of the lanes' surface on the drawn road",
            *("lint: " + s for s in self.lint.lines()),
            f"total {self.total_s:.2f} s",
        ]


@dataclass
class _MarkedGraph:
    """The drawing's road graph with its marks placed, and the light polygons with their approach edges."""

    graph: RoadGraph
    light_names: list[str]
    #: (node, directed edge) per light polygon, in the order of ``light_names``
    light_edges: list[tuple[str, str]]


def import_drawing(folder: str | Path, name: str, *, out_root: str | Path | None = None,
                   maps_dir: str | Path | None = None, nets_dir: str | Path | None = None,
                   lefthand: bool | None = None) -> DrawingImportResult:
    """Drawn map (``folder/drawing.json`` + image) -> ``<root>/maps/NAME`` grid and ``<root>/sumo_nets/NAME`` net.

    ``out_root`` defaults to the project root; ``maps_dir`` / ``nets_dir`` override its two folders.
    ``lefthand``: True / False builds a left- / right-hand net; None chooses from the drawing's location
    (right-hand when it is not georeferenced).

    The grid is the drawing's own raster (cosim.world.drawn); the net comes from the road region's
    centre lines. Light zones of the grid are linked to the net's signals and grid.json re-saved.
    """
    t0 = time.perf_counter()
    targets = ImportTargets.under(name, out_root, maps_dir=maps_dir, nets_dir=nets_dir)
    folder = Path(folder)
    drawing = load_drawing(folder)
    grid = rasterise_drawing(drawing)
    grid.name = name
    road = grid.codes != Code.OFF_ROAD
    side = choose_traffic_side(lefthand, georeferenced_box(grid.georeference, grid.bounds_xy_m))
    marked = _marked_graph(drawing, grid, road, side.lefthand)
    with staged_build(targets) as build:
        write_plain_xml(marked.graph, build.net_dir)  # kept next to the net: the editable source of it
        t_nc = time.perf_counter()
        log = run_netconvert(["--node-files", str(build.net_dir / "net.nod.xml"),
                              "--edge-files", str(build.net_dir / "net.edg.xml"),
                              "--connection-files", str(build.net_dir / "net.con.xml"), *NETCONVERT_PLAIN_OPTIONS,
                              *(["--lefthand", "true"] if side.lefthand else [])],
                             build.net_file, what=f"net of the drawing {folder}")
        netconvert_s = time.perf_counter() - t_nc
        build.write_netconvert_log(log)
        net = read_net(build.net_file)
        by_name = {z.name: z for z in grid.zones}
        linked = link_light_zones(net, [by_name[n] for n in marked.light_names], marked.light_edges, side.lefthand)
        linked_by_index = {z.index: z for z in linked}
        grid.zones = [linked_by_index.get(z.index, z) for z in grid.zones]
        coverage = lane_coverage(grid, net, road_mask=road)
        surface = lane_coverage(grid, net, road_mask=road, reach_lane_widths=0.5)
        on_road = lanes_on_road(grid, net, road_mask=road)
        grid.source.update({"net": f"sumo_nets/{name}/{name}.net.xml", "lane_coverage": round(coverage, 4),
                            "lane_surface_coverage": round(surface, 4), "lanes_on_road": round(on_road, 4)})
        lint = record_lint(grid, net)
        build.write_record({
            "source": _project_relative(folder), "lane_coverage": coverage, "lane_surface_coverage": surface,
            "lanes_on_road": on_road, "lint": lint.to_json(), "traffic_side": side.to_json(),
            "nodes": len(marked.graph.nodes), "roads": len(marked.graph.segments)})
        in_place = targets.map_dir.resolve() == folder.resolve()
        _stage_map(build, folder, drawing, grid, in_place)
        build.publish(map_in_place=in_place)
    return DrawingImportResult(name=name, net_file=targets.net_file, map_dir=targets.map_dir, grid=grid,
                               lint=lint, lane_coverage=coverage, lane_surface_coverage=surface, lanes_on_road=on_road,
                               graph_nodes=len(marked.graph.nodes),
                               graph_roads=len(marked.graph.segments), netconvert_s=netconvert_s,
                               total_s=time.perf_counter() - t0, traffic_side=side)


def _marked_graph(drawing: Drawing, grid: OccupancyGrid, road: np.ndarray, lefthand: bool) -> _MarkedGraph:
    """The road graph of the drawing's road region, its named junctions named and its marks placed (on the
    near side of their traffic: left when ``lefthand``)."""
    names = {j["id"]: drawing.pixel_to_world(np.array(j["px"], float)) for j in drawing.junctions}
    graph = road_graph_from_mask(grid, road, junction_names=names)

    def world(p) -> np.ndarray:
        return drawing.pixel_to_world(p.points_px)

    def heading(p) -> float | None:
        v = p.extra.get("approach_heading_deg")
        return float(v) if v is not None else None

    light_polys = list(drawing.traffic_lights)
    light_edges = place_marks(
        graph, [world(p) for p in drawing.crosswalks],
        [(world(p), heading(p), p.extra.get("junction")) for p in light_polys],
        [(world(p), heading(p), p.extra.get("junction")) for p in drawing.stop_signs],
        [(world(p), p.limit_kmh) for p in drawing.speed_limits], lefthand=lefthand)
    return _MarkedGraph(graph, [p.id for p in light_polys], light_edges)


def _stage_map(build: StagedBuild, folder: Path, drawing: Drawing, grid: OccupancyGrid, in_place: bool) -> None:
    """The map folder's files into the build: the grid, and (unless rebuilt in place) the drawing and its image."""
    if not in_place:
        shutil.copy2(folder / DRAWING_JSON, build.map_dir / DRAWING_JSON)
        if drawing.image:
            shutil.copy2(folder / drawing.image, build.map_dir / drawing.image)
    grid.save(build.map_dir)


def _project_relative(p: Path) -> str:
    """``p`` relative to the project root when inside it (as recorded in import.json), else absolute."""
    try:
        return Path(p).resolve().relative_to(paths.PROJECT_ROOT.resolve()).as_posix()
    except ValueError:
        return Path(p).resolve().as_posix()
