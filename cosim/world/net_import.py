"""The steps every net-backed import shares once its SUMO net is built: widen, rasterise, lint, record.

``cosim import osm`` builds its net with netconvert from an extract, ``cosim import net`` and
``cosim import sumocfg`` start from an existing net; from there all of them go the same way:
car lanes narrower than the car needs are widened (a netconvert patch of the net), the net is
rasterised into the grid with its linked zones, the lint is recorded, and the staged build's
``import.json`` says where it all came from.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence


from cosim.world.grid import OccupancyGrid
from cosim.world.import_staging import StagedBuild, record_lint
from cosim.world.lane_widening import min_car_lane_width_m, narrow_car_lanes, widening_patch_xml
from cosim.world.net_lanes import read_net
from cosim.world.net_quality import NetLint
from cosim.world.net_raster import RasterOptions, rasterise_net
from cosim.world.sumo_tools import run_netconvert
from cosim.world.traffic_side import TrafficSide


@dataclass
class Widening:
    """What :func:`widen_narrow_lanes` did: the net as it now is, how many lanes, to what width, the log."""

    net: Any
    lanes_widened: int
    widened_to_m: float
    log: str


def widen_narrow_lanes(build: StagedBuild, net, *, what: str, header_options: Sequence[str] = ()) -> Widening:
    """Car lanes narrower than the car needs, widened to exactly that in ``build.net_file`` (a netconvert pass).

    ``net`` is the sumolib net of ``build.net_file``; the result carries the net re-read when it changed.
    """
    min_width = math.ceil(min_car_lane_width_m() * 100.0 - 1e-9) / 100.0  # netconvert writes centimetres
    narrow = narrow_car_lanes(net, min_width)
    if not narrow:
        return Widening(net, 0, min_width, "")
    patch = build.folder / "widen.edg.xml"
    patch.write_text(widening_patch_xml(narrow, min_width))
    before = build.folder / "before_widening.net.xml"
    build.net_file.replace(before)
    log = run_netconvert(["-s", str(before), "--edge-files", str(patch)], build.net_file,
                         what=f"{what} with its narrow car lanes widened",
                         header_options=[*header_options, "then", f"car lanes widened to {min_width:.3f} m"])
    return Widening(read_net(build.net_file), len(narrow), min_width, log)


@dataclass
class NetImportResult:
    """What a net-backed import wrote and its figures (the lines ``cosim import`` prints)."""

    name: str
    net_file: Path
    map_dir: Path
    grid: OccupancyGrid
    lint: NetLint
    netconvert_s: float
    raster_s: float
    total_s: float
    netconvert_warnings: int = 0
    traffic_side: TrafficSide | None = None

    def report_lines(self) -> list[str]:
        g = self.grid
        counts = g.code_counts()
        kinds = {3: "light", 4: "stop", 7: "speed"}
        zone_counts = ", ".join(f"{sum(1 for z in g.zones if z.code == c)} {n}" for c, n in kinds.items())
        side = [self.traffic_side.report_line()] if self.traffic_side else []
        return [
            f"net:  {self.net_file}  (netconvert {self.netconvert_s:.2f} s, {self.netconvert_warnings} warnings)",
            *side,
            f"grid: {self.map_dir}  {g.width} x {g.height} cells at {g.resolution_m} m "
            f"(rasterised in {self.raster_s:.2f} s); road {counts[1]}, crosswalk {counts[2]}, light {counts[3]}, "
            f"stop {counts[4]}, speed {counts[7]} cells; zones: {zone_counts}",
            *("lint: " + s for s in self.lint.lines()),
            *self.extra_lines(),
            f"total {self.total_s:.2f} s",
        ]

    def extra_lines(self) -> list[str]:
        """What one kind of import adds to the report (before the total)."""
        return []


@dataclass
class MapWrite:
    """The grid and lint :func:`write_map` made, and the raster time."""

    grid: OccupancyGrid
    lint: NetLint
    raster_s: float


def write_map(build: StagedBuild, net, *, resolution_m: float, raster: RasterOptions | None,
              source: dict[str, Any], record: dict[str, Any], widening: Widening,
              traffic_side: TrafficSide | None = None) -> MapWrite:
    """Rasterise ``net`` into the build's map folder, lint it, and write the build's ``import.json``.

    ``source``: the grid's provenance (grid.json "source"); ``record``: the import's own figures,
    to which the lint, raster time, resolution and traffic side are added.
    """
    t_r = time.perf_counter()
    opt = raster or RasterOptions()
    opt.resolution_m = resolution_m
    if traffic_side is not None:
        opt.lefthand = traffic_side.lefthand
        source = {**source, "traffic_side": traffic_side.name}
    grid = rasterise_net(net, opt, name=build.targets.name, source=source, tiles_dir=build.map_dir)
    lint = record_lint(grid, net, lanes_widened=widening.lanes_widened, widened_to_m=widening.widened_to_m)
    grid.save(build.map_dir)
    raster_s = time.perf_counter() - t_r
    full = {**record, "lint": lint.to_json(), "raster_s": round(raster_s, 3), "resolution_m": resolution_m}
    if traffic_side is not None:
        full["traffic_side"] = traffic_side.to_json()
    build.write_record(full)
    return MapWrite(grid, lint, raster_s)


def count_warnings(log: str) -> int:
    """netconvert's warnings in a log."""
    return sum(1 for line in log.splitlines() if line.startswith("Warning"))
