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
from cosim.world.grid import OccupancyGrid, Zone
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


class NetPainter:
    """Draws world-frame shapes onto a grid's codes and zone index (sub-pixel accurate)."""

    def __init__(self, grid: OccupancyGrid):
        self.grid = grid
        self.codes = grid.codes
        if grid.zone_index is None:
            grid.zone_index = np.zeros(grid.shape, dtype=np.uint16)
        self.zone_index = grid.zone_index

    def _px(self, xy: np.ndarray) -> np.ndarray:
        rc = self.grid.world_to_cell_float(np.asarray(xy, dtype=float))
        return np.round(rc[:, ::-1] * _SCALE).astype(np.int32)

    def width_px(self, width_m: float) -> int:
        return max(1, int(round(width_m / self.grid.resolution_m)))

    def fill_polygon(self, xy: np.ndarray, code: int, only_on_road: bool = False) -> None:
        if len(xy) < 3:
            return
        if not only_on_road:
            cv2.fillPoly(self.codes, [self._px(xy)], int(code), lineType=cv2.LINE_8, shift=_SHIFT)
            return
        mask, (r0, r1, c0, c1) = self._mask_polygon(xy)
        if mask is None:
            return
        sub = self.codes[r0:r1, c0:c1]
        sub[(mask > 0) & (sub != Code.OFF_ROAD)] = int(code)

    def polyline(self, xy: np.ndarray, width_m: float, code: int) -> None:
        if len(xy) < 2:
            return
        cv2.polylines(self.codes, [self._px(xy)], False, int(code), thickness=self.width_px(width_m),
                      lineType=cv2.LINE_8, shift=_SHIFT)

    def _mask_polygon(self, xy: np.ndarray):
        pts = self._px(xy)
        lo = np.floor(pts.min(axis=0) / _SCALE).astype(int) - 1
        hi = np.ceil(pts.max(axis=0) / _SCALE).astype(int) + 2
        c0, r0 = max(0, lo[0]), max(0, lo[1])
        c1, r1 = min(self.grid.width, hi[0]), min(self.grid.height, hi[1])
        if c1 <= c0 or r1 <= r0:
            return None, (0, 0, 0, 0)
        mask = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
        shifted = pts - np.array([c0 * _SCALE, r0 * _SCALE], dtype=np.int32)
        cv2.fillPoly(mask, [shifted], 1, lineType=cv2.LINE_8, shift=_SHIFT)
        return mask, (r0, r1, c0, c1)

    def zone(self, polygon_xy: np.ndarray, code: int, zone_idx: int) -> int:
        """Paint a zone over road cells; returns the number of cells it took."""
        mask, (r0, r1, c0, c1) = self._mask_polygon(polygon_xy)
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


_LIGHT_DIR_PREFERENCE = {"s": 0, "t": 5, "r": 2, "l": 3, "R": 2, "L": 3}


def light_links(net) -> dict[str, tuple[str, int]]:
    """Incoming car lane id -> (tls id, link index) of its most straight signal-controlled link."""
    best: dict[str, tuple[int, str, int]] = {}
    for tls in net.getTrafficLights():
        for in_lane, out_lane, link_index in tls.getConnections():
            if not is_car_lane(in_lane) or in_lane.getEdge().getFunction() in ("crossing", "walkingarea"):
                continue
            direction = "s"
            for c in in_lane.getOutgoing():
                if c.getToLane() is out_lane:
                    direction = c.getDirection()
            rank = _LIGHT_DIR_PREFERENCE.get(direction, 4)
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


def rasterise_net(net, options: RasterOptions | None = None, *, name: str = "",
                  source: dict[str, Any] | None = None) -> OccupancyGrid:
    """Rasterise a SUMO net (a sumolib net or a path) into an occupancy grid with linked zones."""
    opt = options or RasterOptions()
    if isinstance(net, (str, Path)):
        net = read_net(net)
    res = float(opt.resolution_m)
    if not res > 0:
        raise CosimError(f"grid resolution must be > 0 m, got {res}")
    xmin, ymin, xmax, ymax = opt.bounds_xy_m or car_edge_bounds(net, opt.margin_m)
    width = int(np.ceil((xmax - xmin) / res))
    height = int(np.ceil((ymax - ymin) / res))
    if width * height > 400_000_000:
        raise CosimError(f"the grid would be {width} x {height} cells at {res} m: choose a coarser --resolution")
    grid = OccupancyGrid(codes=np.zeros((height, width), np.uint8), resolution_m=res,
                         origin_xy_m=(xmin + 0.5 * res, ymax - 0.5 * res), name=name,
                         zone_index=np.zeros((height, width), np.uint16),
                         georeference=net_georeference(net), source=dict(source or {}))
    paint = NetPainter(grid)

    # junction areas that cars cross, then walking areas back off-road
    for node in net.getNodes():
        shape = node.getShape()
        if len(shape) >= 3 and node.getType() not in ("dead_end",) and any(
                is_car_lane(l) for e in node.getIncoming() for l in e.getLanes()) and any(
                is_car_lane(l) for e in node.getOutgoing() for l in e.getLanes()):
            paint.fill_polygon(np.asarray(shape), Code.ROAD)
    for e in net.getEdges(withInternal=True):
        if e.getFunction() == "walkingarea":
            for lane in e.getLanes():
                shp = np.asarray(lane.getShape())
                if len(shp) >= 3:
                    paint.fill_polygon(shp, Code.OFF_ROAD)
    # vehicle lanes, normal and internal
    car_lanes = [l for e in car_edges(net, internal=True) for l in e.getLanes() if is_car_lane(l)]
    leads_to = {c.getViaLaneID(): c.getToLane() for e in car_edges(net) for l in e.getLanes() if is_car_lane(l)
                for c in l.getOutgoing() if c.getViaLaneID()}
    for lane in car_lanes:
        shp = np.asarray(lane.getShape())
        width = lane.getWidth()
        if lane.getEdge().getFunction() == "internal":
            # through a junction: the band a car's body sweeps with its rear axle on the lane's centre
            width = raster_band_m(swept_width_m(min_turn_radius_of(shp[:, :2])), width, res)
            after = leads_to.get(lane.getID())
            if after is not None and width > after.getWidth():
                # the front, still yawed from the turn, overhangs the first metres of the lane it leads to
                head = polyline_tail(np.asarray(after.getShape())[::-1, :2], DEFAULT_FRONT_OFFSET_M)[::-1]
                paint.polyline(head, width, Code.ROAD)
        else:
            # a bend inside an edge tighter than the lane leaves the body room for: that band at the bend
            for band_xy, band_m in bend_sweeps(shp[:, :2], width, res):
                paint.polyline(band_xy, band_m, Code.ROAD)
        paint.polyline(shp, width, Code.ROAD)
    # crossings over road
    n_crossings = 0
    for e in net.getEdges(withInternal=True):
        if e.getFunction() == "crossing":
            n_crossings += 1
            for lane in e.getLanes():
                shp = np.asarray(lane.getShape())
                if len(shp) >= 2:
                    paint.fill_polygon(polyline_outline(shp, lane.getWidth()), Code.CROSSWALK, only_on_road=True)

    zones: list[Zone] = []

    def add_zone(code: int, poly: np.ndarray, name_: str, **links: Any) -> None:
        idx = len(zones) + 1
        if paint.zone(poly, code, idx) > 0:
            zones.append(Zone(index=idx, code=int(code), name=name_,
                              polygon_xy_m=tuple((round(float(x), 3), round(float(y), 3)) for x, y in poly),
                              **links))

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
    lights = light_links(net)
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
    grid.zones = zones
    grid.source.setdefault("crossings", n_crossings)
    return grid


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
