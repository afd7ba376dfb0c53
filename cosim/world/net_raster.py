"""Rasterising a SUMO net into an :class:`~cosim.world.grid.OccupancyGrid` with linked zones, and
the band of cells its car lanes cover (for the coverage checks of net_quality).

Rules (what a car may occupy):

- vehicle lanes (normal and internal) and the junction areas they cross -> road (1); an internal
  lane at least as wide as the default car's body sweeps on it (:mod:`.lane_widening`);
- pedestrian crossings -> crosswalk (2), only over road;
- the last ``approach_m`` of each signal-controlled lane -> light zone (3), linked to its tls id and
  link index (the straight link when a lane has several);
- the last ``approach_m`` of a stop-controlled lane -> stop zone (4);
- lanes slower than ``speed_zone_below_kmh`` -> speed zone (7) carrying the lane's limit;
- sidewalks, walking areas and everything else stay off-road (0).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from cosim.errors import CosimError
from cosim.world.codes import Code
from cosim.world.grid import CODES_STEM, ZONES_STEM, OccupancyGrid, TiledGrid, Zone
from cosim.world.grid_tiles import TILE_PX, TiledArray, TileWriter, remap_tiles
from cosim.world.net_lanes import GRID_MARGIN_M, car_edge_bounds, car_edges, is_car_lane, net_georeference, read_net
from cosim.world.lane_widening import (DEFAULT_FRONT_OFFSET_M, bend_sweeps, min_turn_radius_of, raster_band_m,
                                       swept_width_m)
from cosim.world.polyline import polyline_outline, polyline_tail

#: Default length of the light / stop zone painted before a stop line.
APPROACH_M = 4.0
#: Lanes slower than this become speed-limit zones (our car's default maximum is 20 km/h).
SPEED_ZONE_BELOW_KMH = 20.0
#: Sub-pixel bits for OpenCV drawing.
_SHIFT = 4
_SCALE = 1 << _SHIFT
#: The largest grid made in memory (cells); imports write tiles and have no limit.
MAX_IN_MEMORY_CELLS = 400_000_000


class NetPainter:
    """Draws world-frame shapes onto a grid's codes and zone index (sub-pixel accurate).

    The arrays may be a band of the grid (rows ``row0`` on, columns ``col0`` on): the shapes'
    fixed-point pixel coordinates are those of the whole grid moved by whole cells, so a band
    holds exactly the cells the whole grid would (OpenCV's fills only clip, they do not round
    differently). ``valid_shape`` is the part of the arrays that lies on the grid (a band may be
    padded to whole tiles); zone cell counts look only there.
    """

    def __init__(self, grid: OccupancyGrid, codes: np.ndarray | None = None, zone_index: np.ndarray | None = None,
                 row0: int = 0, col0: int = 0, valid_shape: tuple[int, int] | None = None):
        self.grid = grid
        if codes is None:
            codes = grid.codes
            if grid.zone_index is None:
                grid.zone_index = np.zeros(grid.shape, dtype=np.uint16)
            zone_index = grid.zone_index
        self.codes = codes
        self.zone_index = zone_index
        self.row0, self.col0 = int(row0), int(col0)
        self.valid_shape = valid_shape or codes.shape
        self._offset = np.array([self.col0 * _SCALE, self.row0 * _SCALE], dtype=np.int32)

    def grid_px(self, xy: np.ndarray) -> np.ndarray:
        """World points -> fixed-point [col, row] of the whole grid (OpenCV's shift)."""
        rc = self.grid.world_to_cell_float(np.asarray(xy, dtype=float))
        return np.round(rc[:, ::-1] * _SCALE).astype(np.int32)

    def _px(self, xy: np.ndarray) -> np.ndarray:
        return self.grid_px(xy) - self._offset

    def width_px(self, width_m: float) -> int:
        return max(1, int(round(width_m / self.grid.resolution_m)))

    def fill_polygon(self, xy: np.ndarray, code: int, only_on_road: bool = False) -> None:
        if len(xy) >= 3:
            self.fill_polygon_px(self.grid_px(xy), code, only_on_road)

    def fill_polygon_px(self, pts: np.ndarray, code: int, only_on_road: bool = False) -> None:
        pts = pts - self._offset
        if not only_on_road:
            cv2.fillPoly(self.codes, [pts], int(code), lineType=cv2.LINE_8, shift=_SHIFT)
            return
        mask, (r0, r1, c0, c1) = self._mask_polygon(pts)
        if mask is None:
            return
        sub = self.codes[r0:r1, c0:c1]
        sub[(mask > 0) & (sub != Code.OFF_ROAD)] = int(code)

    def polyline(self, xy: np.ndarray, width_m: float, code: int) -> None:
        if len(xy) >= 2:
            self.polyline_px(self.grid_px(xy), self.width_px(width_m), code)

    def polyline_px(self, pts: np.ndarray, thickness_px: int, code: int) -> None:
        cv2.polylines(self.codes, [pts - self._offset], False, int(code), thickness=int(thickness_px),
                      lineType=cv2.LINE_8, shift=_SHIFT)

    def _mask_polygon(self, pts: np.ndarray):
        lo = np.floor(pts.min(axis=0) / _SCALE).astype(int) - 1
        hi = np.ceil(pts.max(axis=0) / _SCALE).astype(int) + 2
        c0, r0 = max(0, lo[0]), max(0, lo[1])
        c1, r1 = min(self.valid_shape[1], hi[0]), min(self.valid_shape[0], hi[1])
        if c1 <= c0 or r1 <= r0:
            return None, (0, 0, 0, 0)
        mask = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
        shifted = pts - np.array([c0 * _SCALE, r0 * _SCALE], dtype=np.int32)
        cv2.fillPoly(mask, [shifted], 1, lineType=cv2.LINE_8, shift=_SHIFT)
        return mask, (r0, r1, c0, c1)

    def zone(self, polygon_xy: np.ndarray, code: int, zone_idx: int) -> int:
        """Paint a zone over road cells; returns the number of cells it took."""
        return self.zone_px(self.grid_px(polygon_xy), code, zone_idx)

    def zone_px(self, pts: np.ndarray, code: int, zone_idx: int) -> int:
        mask, (r0, r1, c0, c1) = self._mask_polygon(pts - self._offset)
        if mask is None:
            return 0
        sub = self.codes[r0:r1, c0:c1]
        take = (mask > 0) & (sub != Code.OFF_ROAD)
        sub[take] = int(code)
        self.zone_index[r0:r1, c0:c1][take] = zone_idx
        return int(take.sum())


@dataclass
class RasterOptions:
    """How :func:`rasterise_net` draws a net: cell size, zone lengths and limits, the area drawn."""

    resolution_m: float = 0.2
    approach_m: float = APPROACH_M
    speed_zone_below_kmh: float = SPEED_ZONE_BELOW_KMH
    margin_m: float = GRID_MARGIN_M
    #: (xmin, ymin, xmax, ymax) world metres to rasterise; None = the vehicle lanes plus margin
    bounds_xy_m: tuple[float, float, float, float] | None = None
    #: extra stop-controlled lanes (lane ids), e.g. from OSM highway=stop nodes
    stop_lanes: Sequence[str] = ()
    #: the net drives on the left: a light zone prefers the near-side turn (left) to the far one
    lefthand: bool = False


_LIGHT_DIR_PREFERENCE = {"s": 0, "t": 5, "r": 2, "l": 3, "R": 2, "L": 3}
#: the same on a left-hand net, where the near-side turn is the left one
_LIGHT_DIR_PREFERENCE_LEFTHAND = {"s": 0, "t": 5, "l": 2, "r": 3, "L": 2, "R": 3}


def light_links(net, lefthand: bool = False) -> dict[str, tuple[str, int]]:
    """Incoming car lane id -> (tls id, link index) of its most straight signal-controlled link
    (between turns, the near-side one: right, or left on a ``lefthand`` net)."""
    preference = _LIGHT_DIR_PREFERENCE_LEFTHAND if lefthand else _LIGHT_DIR_PREFERENCE
    best: dict[str, tuple[int, str, int]] = {}
    for tls in net.getTrafficLights():
        for in_lane, out_lane, link_index in tls.getConnections():
            if not is_car_lane(in_lane) or in_lane.getEdge().getFunction() in ("crossing", "walkingarea"):
                continue
            direction = "s"
            for c in in_lane.getOutgoing():
                if c.getToLane() is out_lane:
                    direction = c.getDirection()
            rank = preference.get(direction, 4)
            lid = in_lane.getID()
            if lid not in best or (rank, link_index) < best[lid][:1] + (best[lid][2],):
                best[lid] = (rank, tls.getID(), int(link_index))
    return {lid: (tls_id, idx) for lid, (_, tls_id, idx) in sorted(best.items())}


def stop_lanes(net) -> set[str]:
    """Car lanes that must stop before their junction (stop-sign links or all-way-stop junctions)."""
    out: set[str] = set()
    for e in car_edges(net):
        node_type = e.getToNode().getType()
        for lane in e.getLanes():
            if not is_car_lane(lane):
                continue
            states = {c.getState() for c in lane.getOutgoing()}
            if "s" in states or "w" in states or node_type == "allway_stop":
                out.add(lane.getID())
    return out


@dataclass
class _Shape:
    """One drawing step: what (``fill``, ``road_fill`` = only over road, ``line``, ``zone``), where, how."""

    kind: str
    pts: np.ndarray          # fixed-point [col, row] of the whole grid
    code: int
    arg: int = 0             # line thickness (px) or zone candidate number
    row_lo: int = 0          # rows it may touch (inclusive)
    row_hi: int = 0


@dataclass
class _ZoneCandidate:
    code: int
    poly: np.ndarray
    name: str
    links: dict


def _net_shapes(net, paint: NetPainter, opt: RasterOptions) -> tuple[list[_Shape], list[_ZoneCandidate], int]:
    """Every drawing step of a net in painting order, the zone candidates, and the number of crossings."""
    shapes: list[_Shape] = []

    def add(kind: str, xy: np.ndarray, code: int, arg: int = 0, reach_px: int = 1) -> None:
        pts = paint.grid_px(xy)
        rows = pts[:, 1]
        shapes.append(_Shape(kind, pts, int(code), int(arg), int(rows.min()) // _SCALE - reach_px - 2,
                             -(-int(rows.max()) // _SCALE) + reach_px + 2))

    # junction areas that cars cross, then walking areas back off-road
    for node in net.getNodes():
        shape = node.getShape()
        if len(shape) >= 3 and node.getType() not in ("dead_end",) and any(
                is_car_lane(l) for e in node.getIncoming() for l in e.getLanes()) and any(
                is_car_lane(l) for e in node.getOutgoing() for l in e.getLanes()):
            add("fill", np.asarray(shape), Code.ROAD)
    for e in net.getEdges(withInternal=True):
        if e.getFunction() == "walkingarea":
            for lane in e.getLanes():
                shp = np.asarray(lane.getShape())
                if len(shp) >= 3:
                    add("fill", shp, Code.OFF_ROAD)
    # vehicle lanes, normal and internal
    def add_line(xy: np.ndarray, width_m: float, code: int) -> None:
        if len(xy) >= 2:
            thick = paint.width_px(width_m)
            add("line", xy, code, thick, reach_px=thick // 2 + 1)

    res = paint.grid.resolution_m
    car_lanes = [l for e in car_edges(net, internal=True) for l in e.getLanes() if is_car_lane(l)]
    leads_to = {c.getViaLaneID(): c.getToLane() for e in car_edges(net) for l in e.getLanes() if is_car_lane(l)
                for c in l.getOutgoing() if c.getViaLaneID()}
    for lane in car_lanes:
        shp = np.asarray(lane.getShape())
        if len(shp) < 2:
            continue
        width = lane.getWidth()
        if lane.getEdge().getFunction() == "internal":
            # through a junction: the band a car's body sweeps with its rear axle on the lane's centre
            width = raster_band_m(swept_width_m(min_turn_radius_of(shp[:, :2])), width, res)
            after = leads_to.get(lane.getID())
            if after is not None and width > after.getWidth():
                # the front, still yawed from the turn, overhangs the first metres of the lane it leads to
                head = polyline_tail(np.asarray(after.getShape())[::-1, :2], DEFAULT_FRONT_OFFSET_M)[::-1]
                add_line(head, width, Code.ROAD)
        else:
            # a bend inside an edge tighter than the lane leaves the body room for: that band at the bend
            for band_xy, band_m in bend_sweeps(shp[:, :2], width, res):
                add_line(band_xy, band_m, Code.ROAD)
        add_line(shp, width, Code.ROAD)
    # crossings over road
    n_crossings = 0
    for e in net.getEdges(withInternal=True):
        if e.getFunction() == "crossing":
            n_crossings += 1
            for lane in e.getLanes():
                shp = np.asarray(lane.getShape())
                if len(shp) >= 2:
                    add("road_fill", polyline_outline(shp, lane.getWidth()), Code.CROSSWALK)

    candidates: list[_ZoneCandidate] = []

    def add_zone(code: int, poly: np.ndarray, name_: str, **links: Any) -> None:
        candidates.append(_ZoneCandidate(int(code), poly, name_, links))
        add("zone", poly, code, len(candidates))

    # speed zones: whole slow lanes (normal lanes only; internal lanes keep their junction's code)
    for e in car_edges(net):
        kmh = e.getSpeed() * 3.6
        if kmh < opt.speed_zone_below_kmh - 1e-6:
            for lane in e.getLanes():
                if is_car_lane(lane) and len(lane.getShape()) >= 2:
                    add_zone(Code.SPEED_LIMIT, polyline_outline(np.asarray(lane.getShape()), lane.getWidth()),
                             f"speed {lane.getID()}", speed_limit_kmh=round(kmh, 2))
    # stop and light approaches: the last approach_m before the stop line
    stopping = stop_lanes(net) | set(opt.stop_lanes)
    lights = light_links(net, opt.lefthand)
    for e in car_edges(net):
        for lane in e.getLanes():
            lid = lane.getID()
            if not is_car_lane(lane) or len(lane.getShape()) < 2:
                continue
            tail = polyline_outline(polyline_tail(np.asarray(lane.getShape()), opt.approach_m), lane.getWidth())
            if lid in lights:
                tls_id, link_index = lights[lid]
                add_zone(Code.TRAFFIC_LIGHT, tail, f"light {tls_id}:{link_index} {lid}",
                         tls_id=tls_id, link_index=link_index)
            elif lid in stopping:
                add_zone(Code.STOP_SIGN, tail, f"stop {lid}")
    if len(candidates) >= np.iinfo(np.uint16).max:
        raise CosimError(f"the net has {len(candidates)} light, stop and speed zones; the grid holds at most "
                         f"{np.iinfo(np.uint16).max - 1}")
    return shapes, candidates, n_crossings


def _paint_band(paint: NetPainter, shapes: list[_Shape], row_lo: np.ndarray, row_hi: np.ndarray,
                zone_cells: np.ndarray) -> np.ndarray:
    """Draw every shape that reaches the painter's rows, in order; adds the zone cells taken to ``zone_cells``."""
    r0, r1 = paint.row0, paint.row0 + paint.codes.shape[0]
    counts = np.zeros(8, np.int64)
    for i in np.flatnonzero((row_hi >= r0) & (row_lo < r1)):
        sh = shapes[i]
        if sh.kind == "fill":
            paint.fill_polygon_px(sh.pts, sh.code)
        elif sh.kind == "road_fill":
            paint.fill_polygon_px(sh.pts, sh.code, only_on_road=True)
        elif sh.kind == "line":
            paint.polyline_px(sh.pts, sh.arg, sh.code)
        else:
            zone_cells[sh.arg] += paint.zone_px(sh.pts, sh.code, sh.arg)
    vr, vc = paint.valid_shape
    part = np.bincount(paint.codes[:vr, :vc].ravel(), minlength=8)
    counts[:len(part)] += part[:8]
    return counts


def rasterise_net(net, options: RasterOptions | None = None, *, name: str = "",
                  source: dict[str, Any] | None = None, tiles_dir: str | Path | None = None) -> OccupancyGrid:
    """Rasterise a SUMO net (a sumolib net or a path) into an occupancy grid with linked zones.

    With ``tiles_dir`` the grid is written there as tiles (:class:`~cosim.world.grid.TiledGrid`), one
    band of tile rows at a time, so no size of map is held whole; the cells are the same, bit for
    bit, as those of the grid made in memory.
    """
    opt = options or RasterOptions()
    if isinstance(net, (str, Path)):
        net = read_net(net)
    res = float(opt.resolution_m)
    if not res > 0:
        raise CosimError(f"grid resolution must be > 0 m, got {res}")
    xmin, ymin, xmax, ymax = opt.bounds_xy_m or car_edge_bounds(net, opt.margin_m)
    width = int(np.ceil((xmax - xmin) / res))
    height = int(np.ceil((ymax - ymin) / res))
    if tiles_dir is None and width * height > MAX_IN_MEMORY_CELLS:
        raise CosimError(f"the grid would be {width} x {height} cells at {res} m: too large to hold in memory "
                         "(write it as tiles, as `cosim import` does, or choose a coarser --resolution)")
    origin = (xmin + 0.5 * res, ymax - 0.5 * res)
    georef = net_georeference(net)
    frame = OccupancyGrid(codes=np.zeros((1, 1), np.uint8), resolution_m=res, origin_xy_m=origin)
    frame_painter = NetPainter(frame, np.zeros((1, 1), np.uint8), np.zeros((1, 1), np.uint16))
    shapes, candidates, n_crossings = _net_shapes(net, frame_painter, opt)
    row_lo = np.array([s.row_lo for s in shapes], np.int64)
    row_hi = np.array([s.row_hi for s in shapes], np.int64)
    zone_cells = np.zeros(len(candidates) + 1, np.int64)
    # zones that took cells keep their order and are numbered 1, 2, ... (candidate -> index)
    # painted in bands of whole tiles in either case (OpenCV's fills clip to the band they draw on, and
    # a clipped fill may differ from an unclipped one by a cell): the grid in memory is the tiles' grid
    band_rows, band_cols = TILE_PX, -(-width // TILE_PX) * TILE_PX
    counts = np.zeros(8, np.int64)
    if tiles_dir is None:
        codes = np.zeros((-(-height // band_rows) * band_rows, band_cols), np.uint8)
        zone_index = np.zeros(codes.shape, np.uint16)
        for r0 in range(0, height, band_rows):
            painter = NetPainter(frame, codes[r0:r0 + band_rows], zone_index[r0:r0 + band_rows], row0=r0,
                                 valid_shape=(min(band_rows, height - r0), width))
            counts += _paint_band(painter, shapes, row_lo, row_hi, zone_cells)
        lut, zones = _zone_numbering(candidates, zone_cells)
        grid = OccupancyGrid(codes=codes[:height, :width], resolution_m=res, origin_xy_m=origin, name=name,
                             zone_index=lut[zone_index[:height, :width]], georeference=georef,
                             source=dict(source or {}))
    else:
        tiles_dir = Path(tiles_dir)
        writers = (TileWriter(tiles_dir, CODES_STEM, (height, width), np.uint8, TILE_PX),
                   TileWriter(tiles_dir, ZONES_STEM, (height, width), np.uint16, TILE_PX))
        for r0 in range(0, height, band_rows):
            codes = np.zeros((band_rows, band_cols), np.uint8)
            zone_index = np.zeros((band_rows, band_cols), np.uint16)
            painter = NetPainter(frame, codes, zone_index, row0=r0,
                                 valid_shape=(min(band_rows, height - r0), width))
            counts += _paint_band(painter, shapes, row_lo, row_hi, zone_cells)
            writers[0].write_band(codes)
            writers[1].write_band(zone_index)
        for w in writers:
            w.close()
        lut, zones = _zone_numbering(candidates, zone_cells)
        remap_tiles(tiles_dir, ZONES_STEM, np.uint16, lut)
        grid = TiledGrid(codes=TiledArray(tiles_dir, CODES_STEM, (height, width), np.uint8), resolution_m=res,
                         origin_xy_m=origin, name=name,
                         zone_index=TiledArray(tiles_dir, ZONES_STEM, (height, width), np.uint16),
                         georeference=georef, source=dict(source or {}), folder=tiles_dir,
                         counts=[int(v) for v in counts])
    grid.zones = zones
    grid.source.setdefault("crossings", n_crossings)
    return grid


def _zone_numbering(candidates: list[_ZoneCandidate], zone_cells: np.ndarray) -> tuple[np.ndarray, list[Zone]]:
    """Candidate number -> zone index (0 for candidates that took no cell), and the zones."""
    lut = np.zeros(len(candidates) + 1, np.uint16)
    zones: list[Zone] = []
    for k, cand in enumerate(candidates, start=1):
        if zone_cells[k] > 0:
            idx = len(zones) + 1
            lut[k] = idx
            zones.append(Zone(index=idx, code=cand.code, name=cand.name,
                              polygon_xy_m=tuple((round(float(x), 3), round(float(y), 3)) for x, y in cand.poly),
                              **cand.links))
    return lut, zones


def lane_band(grid: OccupancyGrid, net, reach_lane_widths: float) -> np.ndarray:
    """Cells within ``reach_lane_widths`` lane widths of a car lane's centre line."""
    if isinstance(net, (str, Path)):
        net = read_net(net)
    paint_grid = OccupancyGrid(codes=np.zeros(grid.shape, np.uint8), resolution_m=grid.resolution_m,
                               origin_xy_m=grid.origin_xy_m)
    painter = NetPainter(paint_grid)
    for e in car_edges(net, internal=True):
        for lane in e.getLanes():
            if is_car_lane(lane):
                # within k lane widths of the centre line = a band 2k lane widths wide
                painter.polyline(np.asarray(lane.getShape()), 2.0 * reach_lane_widths * lane.getWidth(), 1)
    return paint_grid.codes > 0
