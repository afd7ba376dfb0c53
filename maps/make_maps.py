#!/usr/bin/env python3
"""Generate our own drawn maps: maps/track and maps/campus (annotation, image, grid).

Everything is built from centre lines and rectangles in world metres, turned into
pixel polygons of the drawn-map format (cosim/world/drawn.py), rendered to
map.png and rasterised to grid.png/grid.json/zones.png. Deterministic: running it
again gives the same files byte for byte.

    .venv/bin/python maps/make_maps.py            # both maps into maps/
    .venv/bin/python maps/make_maps.py --out DIR  # somewhere else

Right-hand traffic: a light or stop zone covers the incoming lane of one
approach, just before its junction (``junction`` and ``approach_heading_deg``
say which), so the SUMO net builder can tie it to that junction's signal.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from cosim.world import georef  # noqa: E402
from cosim.world.codes import Code  # noqa: E402
from cosim.world.drawn import (Drawing, DrawnPolygon, TwoPoint, rasterise_drawing,  # noqa: E402
                               write_drawing_image)
from cosim.world.grid import OccupancyGrid  # noqa: E402
from cosim.world.raster import thick_polyline_px  # noqa: E402

RESOLUTION_M = 0.2


class Builder:
    """Collects polygons given in world metres into a :class:`Drawing` of size width_m x height_m."""

    def __init__(self, name: str, width_m: float, height_m: float, s: float = RESOLUTION_M,
                 description: str = ""):
        self.s = s
        self.w_px = int(round(width_m / s))
        self.h_px = int(round(height_m / s))
        self.drawing = Drawing(name=name, width_px=self.w_px, height_px=self.h_px, metres_per_pixel=s,
                               description=description)

    def px(self, xy_m) -> np.ndarray:
        xy = np.asarray(xy_m, dtype=float)
        return np.stack([xy[..., 0] / self.s, self.h_px - 1 - xy[..., 1] / self.s], axis=-1)

    def add(self, kind: str, pid: str, polygon_xy_m, limit_kmh: float | None = None, **extra) -> None:
        pts = np.round(self.px(polygon_xy_m), 3)
        self.drawing.polygons(kind).append(DrawnPolygon(kind=kind, id=pid, points_px=pts, limit_kmh=limit_kmh,
                                                        extra=extra))

    def rect(self, kind: str, pid: str, x0: float, y0: float, x1: float, y1: float, **extra) -> None:
        self.add(kind, pid, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)], **extra)

    def strip(self, kind: str, pid: str, centre_xy_m, width_m: float, **extra) -> None:
        """A road strip of ``width_m`` around a centre line (world metres)."""
        c = np.asarray(centre_xy_m, dtype=float)
        poly_px = thick_polyline_px(self.px(c), 0.5 * width_m / self.s)
        self.drawing.polygons(kind).append(DrawnPolygon(
            kind=kind, id=pid, points_px=np.round(poly_px, 3),
            extra={"width_m": width_m, **extra, "centre_line": np.round(self.px(c), 3).tolist()}))

    def junction(self, jid: str, x: float, y: float) -> None:
        self.drawing.junctions.append({"id": jid, "px": np.round(self.px([x, y]), 3).tolist()})


def arc(cx: float, cy: float, r: float, a0_deg: float, a1_deg: float, step_deg: float = 3.0) -> np.ndarray:
    n = max(2, int(math.ceil(abs(a1_deg - a0_deg) / step_deg)) + 1)
    a = np.radians(np.linspace(a0_deg, a1_deg, n))
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=-1)


# --------------------------------------------------------------------------- track
def build_track() -> Drawing:
    """A 150 m x 250 m circuit: a rounded-rectangle loop with a ring road inside, joined by two spurs.

    Loop centre line x 15..135 m, y 15..235 m, corner radius 20 m; ring centre (75, 165) m,
    radius 25 m; spurs along y = 165 m. Roads 7 m wide. Driven clockwise (north on the west side).
    """
    b = Builder("track", 150.0, 250.0, description=(
        "Closed circuit (rounded rectangle, 7 m roads) with a ring road joined to it by two spurs; "
        "one crosswalk, one traffic light, one stop sign, one 10 km/h zone."))
    road_w = 7.0
    x0, x1, y0, y1, rc = 15.0, 135.0, 15.0, 235.0, 20.0
    # loop in two overlapping halves (a strip polygon must be an open polyline)
    east_half = np.concatenate([
        [[70.0, y0]], arc(x1 - rc, y0 + rc, rc, -90, 0), arc(x1 - rc, y1 - rc, rc, 0, 90), [[70.0, y1]]])
    west_half = np.concatenate([
        [[80.0, y1]], arc(x0 + rc, y1 - rc, rc, 90, 180), arc(x0 + rc, y0 + rc, rc, 180, 270), [[80.0, y0]]])
    b.strip("roads", "loop_east", east_half, road_w)
    b.strip("roads", "loop_west", west_half, road_w)
    ring_c, ring_r = (75.0, 165.0), 25.0
    b.strip("roads", "ring_north", arc(*ring_c, ring_r, -10, 190), road_w)
    b.strip("roads", "ring_south", arc(*ring_c, ring_r, 170, 370), road_w)
    b.strip("roads", "spur_west", [[x0, 165.0], [ring_c[0] - ring_r + 1.0, 165.0]], road_w)
    b.strip("roads", "spur_east", [[ring_c[0] + ring_r - 1.0, 165.0], [x1, 165.0]], road_w)
    b.junction("J_west", x0, 165.0)
    b.junction("J_east", x1, 165.0)
    b.junction("J_ring_west", ring_c[0] - ring_r, 165.0)
    b.junction("J_ring_east", ring_c[0] + ring_r, 165.0)
    hw = road_w / 2
    b.rect("crosswalks", "cw_west", x0 - hw - 0.5, 138.0, x0 + hw + 0.5, 142.0, junction="J_west")
    b.rect("traffic_lights", "tl_west", x0, 148.0, x0 + hw + 0.5, 156.0,
           junction="J_west", approach_heading_deg=90.0)
    b.rect("stop_signs", "stop_east", x1 - hw - 0.5, 174.0, x1, 180.0,
           junction="J_east", approach_heading_deg=-90.0)
    b.rect("speed_limits", "speed_south", 45.0, y0 - hw - 0.5, 105.0, y0 + hw + 0.5, limit_kmh=10.0)
    return b.drawing


# --------------------------------------------------------------------------- campus
#: Where the campus is placed on the globe (near the seed's IST campus, Lisbon): its south-west corner.
CAMPUS_ANCHOR_LATLON_DEG = (38.7350, -9.1410)


def build_campus() -> Drawing:
    """A 300 m x 300 m campus: a 3 x 3 street grid (9 junctions) with two avenues crossing in the middle.

    Avenues (10 m, two lanes each way) along x = 150 m and y = 150 m run to the map borders;
    streets (6 m) along x = 40, 260 m and y = 40, 260 m close the grid. Buildings fill the four
    blocks; two towers (55-60 m) beside the north-south avenue shadow GPS there.
    """
    b = Builder("campus", 300.0, 300.0, description=(
        "Campus street grid: avenues 10 m wide crossing at the centre and running to the borders, "
        "6 m streets around; 9 junctions, 6 crosswalks, 2 traffic-light approaches at the centre, "
        "2 stop approaches, a 10 km/h zone, GPS breakups beside two towers."))
    ave_w, st_w = 10.0, 6.0
    ah, sh = ave_w / 2, st_w / 2
    b.strip("roads", "avenue_ns", [[150.0, -1.0], [150.0, 301.0]], ave_w, road_class="avenue")
    b.strip("roads", "avenue_ew", [[-1.0, 150.0], [301.0, 150.0]], ave_w, road_class="avenue")
    for pid, a, b0, b1, vertical in (("street_west", 40.0, 40.0 - sh, 260.0 + sh, True),
                                     ("street_east", 260.0, 40.0 - sh, 260.0 + sh, True),
                                     ("street_south", 40.0, 40.0 - sh, 260.0 + sh, False),
                                     ("street_north", 260.0, 40.0 - sh, 260.0 + sh, False)):
        line = [[a, b0], [a, b1]] if vertical else [[b0, a], [b1, a]]
        b.strip("roads", pid, line, st_w, road_class="street")
    # junction ids J_<row><col>: row s/c/n (y = 40/150/260 m), col w/c/e (x = 40/150/260 m)
    for y, row in ((40.0, "s"), (150.0, "c"), (260.0, "n")):
        for x, col in ((40.0, "w"), (150.0, "c"), (260.0, "e")):
            b.junction(f"J_{row}{col}", x, y)

    # crosswalks: 4 m deep, across the whole road, 3 m before the junction box
    b.rect("crosswalks", "cw_centre_south", 150 - ah - 1, 138.0, 150 + ah + 1, 142.0, junction="J_cc")
    b.rect("crosswalks", "cw_centre_north", 150 - ah - 1, 158.0, 150 + ah + 1, 162.0, junction="J_cc")
    b.rect("crosswalks", "cw_centre_west", 138.0, 150 - ah - 1, 142.0, 150 + ah + 1, junction="J_cc")
    b.rect("crosswalks", "cw_centre_east", 158.0, 150 - ah - 1, 162.0, 150 + ah + 1, junction="J_cc")
    b.rect("crosswalks", "cw_east_north", 260 - sh - 1, 158.0, 260 + sh + 1, 161.0, junction="J_ce")
    b.rect("crosswalks", "cw_north_west", 139.0, 260 - sh - 1, 142.0, 260 + sh + 1, junction="J_nc")
    # traffic lights: incoming lane of one approach, ending 2 m before its crosswalk
    b.rect("traffic_lights", "tl_centre_west", 126.0, 150 - ah - 0.5, 136.0, 150.0,
           junction="J_cc", approach_heading_deg=0.0)
    b.rect("traffic_lights", "tl_centre_south", 150.0, 126.0, 150 + ah + 0.5, 136.0,
           junction="J_cc", approach_heading_deg=90.0)
    # stop signs: incoming lane, just before the junction box
    b.rect("stop_signs", "stop_east_west", 244.0, 150 - ah - 0.5, 252.0, 150.0,
           junction="J_ce", approach_heading_deg=0.0)
    b.rect("stop_signs", "stop_north_north", 150 - ah - 0.5, 266.0, 150.0, 274.0,
           junction="J_nc", approach_heading_deg=-90.0)
    b.rect("speed_limits", "speed_north_street", 205.0, 260 - sh - 1, 240.0, 260 + sh + 1, limit_kmh=10.0)
    # GPS breakups: the avenue beside the two towers
    b.rect("gps_breakups", "gps_tower_southwest", 150 - ah - 1, 65.0, 150 + ah + 1, 122.0, building="tower_southwest")
    b.rect("gps_breakups", "gps_tower_northwest", 150 - ah - 1, 172.0, 150 + ah + 1, 235.0, building="tower_northwest")

    for pid, x0, y0, x1, y1, h in (
            ("tower_southwest", 105, 65, 139, 122, 60.0), ("hall_southwest", 50, 50, 95, 95, 12.0),
            ("lab_southwest", 50, 105, 95, 138, 15.0),
            ("tower_northwest", 105, 172, 139, 235, 55.0), ("library_northwest", 50, 162, 95, 250, 18.0),
            ("sports_hall_southeast", 165, 55, 250, 100, 14.0), ("canteen_southeast", 165, 110, 215, 138, 8.0),
            ("admin_northeast", 165, 165, 210, 210, 20.0), ("residence_northeast", 220, 165, 250, 245, 25.0)):
        b.rect("buildings", pid, float(x0), float(y0), float(x1), float(y1), height_m=h, tall=h >= 30)

    # georeference: two reference points on a diagonal, consistent with 0.2 m/px on a flat earth
    anchor = georef.anchor_georeference((0.0, 0.0), *CAMPUS_ANCHOR_LATLON_DEG)
    pts = []
    for col, row in ((100.0, 1399.0), (1399.0, 100.0)):
        xy = b.drawing.pixel_to_world(np.array([col, row]))
        lat, lon = georef.world_to_latlon(anchor, xy)
        pts.append(TwoPoint(px=(col, row), lat_deg=round(float(lat), 9), lon_deg=round(float(lon), 9)))
    b.drawing.two_points = pts
    return b.drawing


# --------------------------------------------------------------------------- checks + main
def check_marks_intact(drawing: Drawing, grid: OccupancyGrid) -> None:
    """Every mark keeps its code on all its cells (no mark hidden by a later one)."""
    counts = np.bincount(grid.zone_index.ravel(), minlength=len(grid.zones) + 1)
    for z in grid.zones:
        if counts[z.index] == 0:
            raise SystemExit(f"{drawing.name}: zone {z.name} is entirely hidden by later marks")
        if not np.all(grid.codes[grid.zone_index == z.index] == z.code):
            raise SystemExit(f"{drawing.name}: zone {z.name} has cells with another code")


def build(drawing: Drawing, out_root: Path) -> OccupancyGrid:
    folder = out_root / drawing.name
    folder.mkdir(parents=True, exist_ok=True)
    write_drawing_image(drawing, folder)
    drawing.save(folder)
    grid = rasterise_drawing(drawing, where=str(folder / "drawing.json"))
    check_marks_intact(drawing, grid)
    grid.save(folder)
    return grid


def describe(grid: OccupancyGrid) -> str:
    w_m, h_m = grid.extent_m
    counts = np.bincount(grid.codes.ravel(), minlength=8)
    per_code = ", ".join(f"{Code(c).name.lower()} {counts[c]}" for c in range(8) if counts[c])
    return (f"{grid.name}: {w_m:.1f} m x {h_m:.1f} m, {grid.width} x {grid.height} cells at {grid.resolution_m} m; "
            f"{len(grid.zones)} zones; cells: {per_code}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "maps", help="folder to write NAME/ map folders into")
    ap.add_argument("--only", choices=["track", "campus"], help="build one map only")
    args = ap.parse_args(argv)
    builders = {"track": build_track, "campus": build_campus}
    for name, fn in builders.items():
        if args.only and name != args.only:
            continue
        print(describe(build(fn(), args.out)))
    build_nets(args.out, [n for n in builders if not args.only or n == args.only])
    return 0


def build_nets(out: Path, names: list[str]) -> None:
    """SUMO nets of the drawings just built, with their light zones linked (`cosim import drawing`)."""
    from cosim.world.drawing_import import import_drawing

    nets = ROOT / "sumo_nets" if out.resolve() == (ROOT / "maps").resolve() else out / "sumo_nets"
    for name in names:
        print(*import_drawing(out / name, name, maps_dir=out, nets_dir=nets).report_lines()[1:4], sep="\n")


if __name__ == "__main__":
    raise SystemExit(main())
