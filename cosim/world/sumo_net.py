"""SUMO networks on the world side: running netconvert, reading a net, rasterising it into an
:class:`~cosim.world.grid.OccupancyGrid`, the net's geo-projection, a lint report and a lane
coverage check.

World frame of a net-backed map = the SUMO net frame (x east, y north, metres), so grid cells and
SUMO positions need no conversion. Rasterising rules (what a car may occupy):

- vehicle lanes (normal and internal) and the junction areas they cross -> road (1);
- pedestrian crossings -> crosswalk (2), only over road;
- the last ``approach_m`` of each signal-controlled lane -> light zone (3), linked to its tls id and
  link index (the straight link when a lane has several);
- the last ``approach_m`` of a stop-controlled lane -> stop zone (4);
- lanes slower than ``speed_zone_below_kmh`` -> speed zone (7) carrying the lane's limit;
- sidewalks, walking areas and everything else stay off-road (0).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from cosim.errors import CosimError, MissingPartError
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid, Zone

#: Default length of the light / stop zone painted before a stop line.
APPROACH_M = 4.0
#: Lanes slower than this become speed-limit zones (our car's default maximum is 20 km/h).
SPEED_ZONE_BELOW_KMH = 20.0
#: Road margin kept around the net's vehicle lanes in the grid.
GRID_MARGIN_M = 5.0
#: The vehicle class whose lanes are road.
CAR_VCLASS = "passenger"
#: Sub-pixel bits for OpenCV drawing.
_SHIFT = 4
_SCALE = 1 << _SHIFT


class NetconvertError(CosimError):
    """netconvert failed or crashed; the message carries the tail of its log."""


# --------------------------------------------------------------------------- SUMO installation
def sumo_home() -> Path:
    """SUMO_HOME of the installed ``eclipse-sumo`` package (set in the environment as a side effect)."""
    try:
        import sumo  # the eclipse-sumo wheel
    except ImportError as e:  # pragma: no cover - dependency of the package
        raise MissingPartError("SUMO is not installed: pip install eclipse-sumo (a dependency of gnc-cosim)") from e
    home = Path(sumo.SUMO_HOME)
    os.environ.setdefault("SUMO_HOME", str(home))
    return home


def sumo_binary(name: str) -> Path:
    """Path of a SUMO program (``netconvert``, ``sumo``, ``sumo-gui``) of the installed package."""
    exe = sumo_home() / "bin" / name
    if os.name == "nt":
        exe = exe.with_suffix(".exe")
    if not exe.is_file():
        raise MissingPartError(f"{exe} not found: the eclipse-sumo package lacks {name}; reinstall it")
    return exe


def _sumo_env() -> dict[str, str]:
    env = dict(os.environ)
    home = sumo_home()
    env["SUMO_HOME"] = str(home)
    proj = home / "data" / "proj"
    if proj.is_dir():
        env.setdefault("PROJ_DATA", str(proj))
        env.setdefault("PROJ_LIB", str(proj))
    return env


def _log_tail(text: str, lines: int = 40) -> str:
    body = text.strip().splitlines()
    return "\n".join(body[-lines:]) if body else "(netconvert wrote nothing)"


def run_netconvert(args: Sequence[str], out_file: str | Path, *, what: str = "net",
                   timeout_s: float = 600.0, header_options: Sequence[str] | None = None) -> str:
    """Run netconvert writing ``out_file``; returns its log.

    The net is written into a temporary folder next to ``out_file`` and moved into place only when
    netconvert succeeds, so a crash never leaves a half-written net. Failure -> NetconvertError
    naming the exit code (or signal) with the tail of the log.
    """
    out_file = Path(out_file)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".netconvert-", dir=out_file.parent) as tmp:
        tmp_net = Path(tmp) / out_file.name
        cmd = [str(sumo_binary("netconvert")), *map(str, args), "-o", str(tmp_net)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, env=_sumo_env(), timeout=timeout_s,
                                  cwd=tmp)
        except subprocess.TimeoutExpired as e:
            raise NetconvertError(f"netconvert building the {what} timed out after {timeout_s:.0f} s") from e
        log = (proc.stdout or "") + (proc.stderr or "")
        if proc.returncode != 0 or not tmp_net.is_file() or tmp_net.stat().st_size == 0:
            how = (f"crashed (signal {-proc.returncode})" if proc.returncode < 0
                   else f"failed (exit code {proc.returncode})")
            raise NetconvertError(
                f"netconvert {how} building the {what}; nothing was written to {out_file}.\n"
                f"command: {' '.join(cmd)}\n--- netconvert log (tail) ---\n{_log_tail(log)}")
        shown = args if header_options is None else header_options
        _normalise_header(tmp_net, " ".join(a for a in map(str, shown) if not a.startswith(("/", "."))))
        os.replace(tmp_net, out_file)
    return log


def _normalise_header(net_file: Path, options: str) -> None:
    """Replace netconvert's header (date, temporary paths) by a fixed note: same inputs, same net file."""
    import re

    text = net_file.read_text()
    m = re.search(r"<!-- generated on .*? by (Eclipse SUMO netconvert [^\n]*)\n.*?-->", text, flags=re.S)
    if m:
        opts = options.replace("--", "")  # no double hyphen inside an XML comment
        note = f"<!-- generated by {m.group(1).strip()} through gnc-cosim `cosim import`; options: {opts} -->"
        text = text[:m.start()] + note + text[m.end():]
        net_file.write_text(text)


# --------------------------------------------------------------------------- reading a net
def read_net(net_file: str | Path):
    """Read a SUMO net with sumolib, internal lanes, pedestrian connections and tls programs included."""
    import sumolib

    p = Path(net_file)
    if not p.is_file():
        raise CosimError(f"SUMO net {p} not found (build it with `cosim import osm|drawing ... --name NAME`)")
    try:
        return sumolib.net.readNet(str(p), withInternal=True, withPedestrianConnections=True,
                                   withPrograms=True)
    except Exception as e:  # sumolib raises plain exceptions for broken XML
        raise CosimError(f"{p}: not a readable SUMO net ({e})") from e


def is_car_lane(lane) -> bool:
    return lane.allows(CAR_VCLASS)


def _car_edges(net, internal: bool = False) -> list:
    out = []
    for e in net.getEdges(withInternal=internal):
        fn = e.getFunction()
        if fn in ("crossing", "walkingarea"):
            continue
        if fn == "internal" and not internal:
            continue
        if any(is_car_lane(l) for l in e.getLanes()):
            out.append(e)
    return out


def car_edge_bounds(net, margin_m: float = GRID_MARGIN_M) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of every vehicle lane, widened by ``margin_m``."""
    pts = [np.asarray(l.getShape()) for e in _car_edges(net, internal=True) for l in e.getLanes()
           if is_car_lane(l)]
    if not pts:
        raise CosimError("the SUMO net has no lane a passenger car may use: nothing to drive on")
    allp = np.concatenate(pts)
    lo = allp.min(axis=0) - margin_m
    hi = allp.max(axis=0) + margin_m
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


# --------------------------------------------------------------------------- geometry helpers
def polyline_outline(xy: np.ndarray, width_m: float) -> np.ndarray:
    """Closed outline (2N, 2) of a polyline widened to ``width_m`` (mitred joints, flat ends)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        raise ValueError("a polyline needs two points")
    d = np.diff(xy, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    n[n == 0] = 1.0
    t = d / n
    normals = np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normals per segment
    vn = np.empty_like(xy)
    vn[0], vn[-1] = normals[0], normals[-1]
    if len(xy) > 2:
        m = normals[:-1] + normals[1:]
        ml = np.linalg.norm(m, axis=1, keepdims=True)
        ml[ml < 1e-9] = 1.0
        m = m / ml
        cos = np.clip(np.sum(m * normals[1:], axis=1, keepdims=True), 0.3, 1.0)  # cap the mitre at ~3.3x
        vn[1:-1] = m / cos
    h = 0.5 * width_m
    return np.concatenate([xy + h * vn, (xy - h * vn)[::-1]])


def polyline_tail(xy: np.ndarray, length_m: float) -> np.ndarray:
    """The last ``length_m`` of a polyline (the whole of it when shorter)."""
    xy = np.asarray(xy, dtype=float)
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    total = float(seg.sum())
    if total <= length_m:
        return xy
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s_start = total - length_m
    i = int(np.searchsorted(s, s_start, side="right")) - 1
    f = (s_start - s[i]) / seg[i] if seg[i] > 0 else 0.0
    start = xy[i] + f * (xy[i + 1] - xy[i])
    return np.concatenate([[start], xy[i + 1:]])


class _Painter:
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


# --------------------------------------------------------------------------- georeference
def net_georeference(net) -> dict[str, Any] | None:
    """The net's projection as a grid georeference (kind "sumo_proj"), or None for a net without one."""
    loc = getattr(net, "_location", {}) or {}
    proj = loc.get("projParameter", "!")
    if not proj or proj == "!":
        return None
    off = [float(v) for v in loc.get("netOffset", "0,0").split(",")]
    return {
        "kind": "sumo_proj",
        "proj_parameter": proj,
        "net_offset_m": off,
        "conv_boundary_m": [float(v) for v in loc.get("convBoundary", "0,0,0,0").split(",")],
        "orig_boundary_deg": [float(v) for v in loc.get("origBoundary", "0,0,0,0").split(",")],
        "note": "world xy = projected(lon, lat) + net_offset_m (SUMO's netOffset)",
    }


# --------------------------------------------------------------------------- rasterising
@dataclass
class RasterOptions:
    resolution_m: float = 0.2
    approach_m: float = APPROACH_M
    speed_zone_below_kmh: float = SPEED_ZONE_BELOW_KMH
    margin_m: float = GRID_MARGIN_M
    #: (xmin, ymin, xmax, ymax) world metres to rasterise; None = the vehicle lanes plus margin
    bounds_xy_m: tuple[float, float, float, float] | None = None
    #: extra stop-controlled lanes (lane ids), e.g. from OSM highway=stop nodes
    stop_lanes: Sequence[str] = ()


_LIGHT_DIR_PREFERENCE = {"s": 0, "t": 5, "r": 2, "l": 3, "R": 2, "L": 3}


def _light_links(net) -> dict[str, tuple[str, int]]:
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


def _stop_lanes(net) -> set[str]:
    """Car lanes that must stop before their junction (stop-sign links or all-way-stop junctions)."""
    out: set[str] = set()
    for e in _car_edges(net):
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
    paint = _Painter(grid)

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
    car_lanes = [l for e in _car_edges(net, internal=True) for l in e.getLanes() if is_car_lane(l)]
    for lane in car_lanes:
        paint.polyline(np.asarray(lane.getShape()), lane.getWidth(), Code.ROAD)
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
    for e in _car_edges(net):
        kmh = e.getSpeed() * 3.6
        if kmh < opt.speed_zone_below_kmh - 1e-6:
            for lane in e.getLanes():
                if is_car_lane(lane) and len(lane.getShape()) >= 2:
                    add_zone(Code.SPEED_LIMIT, polyline_outline(np.asarray(lane.getShape()), lane.getWidth()),
                             f"speed {lane.getID()}", speed_limit_kmh=round(kmh, 2))
    # stop and light approaches: the last approach_m before the stop line
    stop_lanes = _stop_lanes(net) | set(opt.stop_lanes)
    lights = _light_links(net)
    for e in _car_edges(net):
        for lane in e.getLanes():
            lid = lane.getID()
            if not is_car_lane(lane) or len(lane.getShape()) < 2:
                continue
            tail = polyline_outline(polyline_tail(np.asarray(lane.getShape()), opt.approach_m), lane.getWidth())
            if lid in lights:
                tls_id, link_index = lights[lid]
                add_zone(Code.TRAFFIC_LIGHT, tail, f"light {tls_id}:{link_index} {lid}",
                         tls_id=tls_id, link_index=link_index)
            elif lid in stop_lanes:
                add_zone(Code.STOP_SIGN, tail, f"stop {lid}")
    grid.zones = zones
    grid.source.setdefault("crossings", n_crossings)
    return grid


# --------------------------------------------------------------------------- lint
@dataclass
class NetLint:
    """Plausibility figures of a net for driving: connectivity, lights, crossings, dead ends."""

    car_edges: int = 0
    car_length_m: float = 0.0
    #: share (by length) of vehicle edges in the largest strongly connected set
    largest_component_share: float = 0.0
    traffic_lights: int = 0
    signal_links: int = 0
    crossings: int = 0
    #: vehicle edges a car cannot leave (no outgoing vehicle connection, not even a turnaround)
    dead_ends: int = 0
    dead_end_ids: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        dead = f" ({', '.join(self.dead_end_ids[:8])}{', ...' if len(self.dead_end_ids) > 8 else ''})" \
            if self.dead_end_ids else ""
        return [
            f"vehicle edges: {self.car_edges} ({self.car_length_m:.0f} m)",
            f"largest connected component: {100 * self.largest_component_share:.1f} % of the vehicle lanes' length",
            f"traffic lights: {self.traffic_lights} ({self.signal_links} controlled links)",
            f"crossings: {self.crossings}",
            f"dead ends: {self.dead_ends}{dead}",
        ]

    def to_json(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("car_edges", "car_length_m", "largest_component_share",
                                              "traffic_lights", "signal_links", "crossings", "dead_ends",
                                              "dead_end_ids")}


def largest_component_edges(net) -> list:
    """Vehicle edges of the largest strongly connected set (by length): where random trips can run."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges = _car_edges(net)
    if not edges:
        return []
    index = {e.getID(): i for i, e in enumerate(edges)}
    rows, cols = [], []
    for e in edges:
        for to_edge, conns in e.getOutgoing().items():
            if to_edge.getID() in index and any(is_car_lane(c.getFromLane()) and is_car_lane(c.getToLane())
                                                for c in conns):
                rows.append(index[e.getID()])
                cols.append(index[to_edge.getID()])
    n = len(edges)
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    _, labels = connected_components(adj, directed=True, connection="strong")
    lengths = np.array([e.getLength() for e in edges])
    best = int(np.argmax(np.bincount(labels, weights=lengths)))
    return [e for e, lab in zip(edges, labels) if lab == best]


def lint_net(net) -> NetLint:
    edges = _car_edges(net)
    lint = NetLint(car_edges=len(edges), car_length_m=round(float(sum(e.getLength() for e in edges)), 2))
    if edges:
        big = largest_component_edges(net)
        lint.largest_component_share = round(float(sum(e.getLength() for e in big) / max(lint.car_length_m, 1e-9)), 4)
    tls = net.getTrafficLights()
    lint.traffic_lights = len(tls)
    lint.signal_links = sum(len({c[2] for c in t.getConnections()}) for t in tls)
    lint.crossings = sum(1 for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing")
    for e in edges:
        if not any(is_car_lane(c.getFromLane()) and is_car_lane(c.getToLane())
                   for conns in e.getOutgoing().values() for c in conns):
            lint.dead_end_ids.append(e.getID())
    lint.dead_ends = len(lint.dead_end_ids)
    return lint


# --------------------------------------------------------------------------- lane coverage
def lane_coverage(grid: OccupancyGrid, net, road_mask: np.ndarray | None = None,
                  reach_lane_widths: float = 1.0) -> float:
    """Share of road cells lying within ``reach_lane_widths`` lane widths of some vehicle lane's centre line.

    ``road_mask`` defaults to the grid's drivable cells. The check that a net built from a drawing
    covers the drawn roads; ``reach_lane_widths=0.5`` is the stricter "on a lane's surface" figure.
    """
    mask = grid.drivable() if road_mask is None else np.asarray(road_mask, bool)
    n_road = int(mask.sum())
    if n_road == 0:
        return 0.0
    band = _lane_band(grid, net, reach_lane_widths)
    return float(band[mask].sum() / n_road)


def lanes_on_road(grid: OccupancyGrid, net, road_mask: np.ndarray | None = None) -> float:
    """Share of the car lanes' surface lying on road cells: the converse check (lanes off the drawn road)."""
    mask = grid.drivable() if road_mask is None else np.asarray(road_mask, bool)
    band = _lane_band(grid, net, 0.5)
    n = int(band.sum())
    return float(mask[band].sum() / n) if n else 0.0


def _lane_band(grid: OccupancyGrid, net, reach_lane_widths: float) -> np.ndarray:
    """Cells within ``reach_lane_widths`` lane widths of a car lane's centre line."""
    if isinstance(net, (str, Path)):
        net = read_net(net)
    paint_grid = OccupancyGrid(codes=np.zeros(grid.shape, np.uint8), resolution_m=grid.resolution_m,
                               origin_xy_m=grid.origin_xy_m)
    painter = _Painter(paint_grid)
    for e in _car_edges(net, internal=True):
        for lane in e.getLanes():
            if is_car_lane(lane):
                # within k lane widths of the centre line = a band 2k lane widths wide
                painter.polyline(np.asarray(lane.getShape()), 2.0 * reach_lane_widths * lane.getWidth(), 1)
    return paint_grid.codes > 0


def copy_tree_atomic(src: Path, dst: Path) -> None:
    """Replace folder ``dst`` by ``src`` (a finished build) in one rename where possible."""
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if dst.exists():
        old = dst.with_name(f".{dst.name}.old")
        if old.exists():
            shutil.rmtree(old)
        os.replace(dst, old)
    shutil.move(str(src), str(dst))
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# --------------------------------------------------------------------------- path -> edges
class LaneMatcher:
    """Maps world points with headings onto the net's car lanes (vectorised nearest segment).

    Used to give the ego car a SUMO route along its planned path: each sample picks the nearest car
    lane whose direction agrees with the path's heading (within ``max_heading_error_rad``).
    """

    def __init__(self, net, max_heading_error_rad: float = 1.0, max_distance_m: float = 8.0):
        starts, ends, owner = [], [], []
        self.edge_ids: list[str] = []
        for e in _car_edges(net, internal=False):
            k = len(self.edge_ids)
            self.edge_ids.append(e.getID())
            for lane in e.getLanes():
                if is_car_lane(lane):
                    shp = np.asarray(lane.getShape(), dtype=float)
                    if len(shp) >= 2:
                        starts.append(shp[:-1])
                        ends.append(shp[1:])
                        owner.append(np.full(len(shp) - 1, k))
        if not starts:
            raise CosimError("the SUMO net has no car lanes to match a path onto")
        self.a = np.concatenate(starts)
        self.b = np.concatenate(ends)
        self.owner = np.concatenate(owner)
        d = self.b - self.a
        self.len2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
        self.heading = np.arctan2(d[:, 1], d[:, 0])
        self.cos_max = float(np.cos(max_heading_error_rad))
        self.max_distance_m = float(max_distance_m)

    def match(self, xy: np.ndarray, heading_rad: np.ndarray) -> list[str | None]:
        """Edge id per point (None where no lane of the right direction is near)."""
        out: list[str | None] = []
        d = self.b - self.a
        for (x, y), h in zip(np.asarray(xy, float), np.asarray(heading_rad, float)):
            t = np.clip(((x - self.a[:, 0]) * d[:, 0] + (y - self.a[:, 1]) * d[:, 1]) / self.len2, 0.0, 1.0)
            px = self.a[:, 0] + t * d[:, 0] - x
            py = self.a[:, 1] + t * d[:, 1] - y
            dist = np.hypot(px, py)
            ok = np.cos(self.heading - h) >= self.cos_max
            dist = np.where(ok, dist, np.inf)
            i = int(np.argmin(dist))
            out.append(self.edge_ids[self.owner[i]] if dist[i] <= self.max_distance_m else None)
        return out

    def edge_sequence(self, path_xy: np.ndarray, spacing_m: float = 2.0) -> list[str]:
        """Distinct consecutive edges a path runs along (resampled every ``spacing_m``)."""
        xy = np.asarray(path_xy, dtype=float).reshape(-1, 2)
        if len(xy) < 2:
            return [e for e in self.match(xy, np.zeros(len(xy))) if e][:1]
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        keep = np.concatenate([[True], seg > 1e-9])
        xy, s = xy[keep], s[keep]
        if len(xy) < 2:
            return [e for e in self.match(xy[:1], np.zeros(1)) if e][:1]
        samples = np.arange(0.0, s[-1] + 1e-9, spacing_m)
        px = np.interp(samples, s, xy[:, 0])
        py = np.interp(samples, s, xy[:, 1])
        idx = np.clip(np.searchsorted(s, samples, side="right") - 1, 0, len(xy) - 2)
        hd = np.arctan2(xy[idx + 1, 1] - xy[idx, 1], xy[idx + 1, 0] - xy[idx, 0])
        seq: list[str] = []
        for e in self.match(np.stack([px, py], axis=1), hd):
            if e is not None and (not seq or seq[-1] != e):
                seq.append(e)
        return seq


# --------------------------------------------------------------------------- drawn road region -> road graph
#: Lanes are at least this wide; a direction gets floor(half width / this) lanes.
MIN_LANE_WIDTH_M = 2.5
SIDEWALK_WIDTH_M = 2.0
DRAWN_ROAD_SPEED_MPS = 30.0 / 3.6
#: A mark farther than this from a junction (along its road) gets its own split node.
MARK_JUNCTION_REACH_M = 20.0
#: Roads longer than this are built as several edges.
MAX_EDGE_LENGTH_M = 100.0
#: A crosswalk farther than this from its junction box gets its own (split) node.
CROSSWALK_JUNCTION_GAP_M = 1.0
#: ... unless the junction is signalised and the gap is below this: then the junction's signal covers it.
TLS_CROSSWALK_GAP_M = 6.0


@dataclass
class RoadNode:
    id: str
    xy: np.ndarray
    #: 'junction' (3+ roads), 'end' (dead end), 'split' (a mid-block node for a light or stop),
    #: 'crossing' (a mid-block node for a crossing)
    kind: str = "junction"
    tls: bool = False
    stop: bool = False


@dataclass
class RoadSegment:
    """An undirected road between two nodes; SUMO gets ``id`` (u -> v) and ``-id`` (v -> u)."""

    id: str
    u: str
    v: str
    xy: np.ndarray          # (N, 2) centre line, world metres, from u to v
    width_m: float
    speed_mps: float = DRAWN_ROAD_SPEED_MPS

    @property
    def lanes_per_direction(self) -> int:
        return max(1, int(0.5 * self.width_m / MIN_LANE_WIDTH_M + 1e-6))

    @property
    def lane_width_m(self) -> float:
        return 0.5 * self.width_m / self.lanes_per_direction

    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.xy, axis=0), axis=1).sum())


@dataclass
class RoadGraph:
    nodes: dict[str, RoadNode] = field(default_factory=dict)
    segments: dict[str, RoadSegment] = field(default_factory=dict)
    #: (node id, segment id) pairs a crossing spans
    crossings: list[tuple[str, str, float]] = field(default_factory=list)
    #: directed SUMO edge ids whose approach must stop
    stop_edges: set[str] = field(default_factory=set)

    def degree(self, node_id: str) -> int:
        return sum((s.u == node_id) + (s.v == node_id) for s in self.segments.values())


_NB8 = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def _skeleton_graph(road: np.ndarray) -> tuple[dict[int, np.ndarray], list[tuple[int, int, list[tuple[int, int]]]]]:
    """Skeleton of a road mask as node pixel clusters and pixel paths between them."""
    from scipy import ndimage
    from skimage.morphology import skeletonize

    sk = skeletonize(road)
    nb = ndimage.convolve(sk.astype(np.uint8), np.ones((3, 3), np.uint8), mode="constant") - sk.astype(np.uint8)
    deg = np.where(sk, nb, 0)
    node_px = sk & (deg != 2)
    labels, n_nodes = ndimage.label(node_px, structure=np.ones((3, 3)))
    h, w = sk.shape
    visited = np.zeros_like(sk, dtype=bool)
    paths: list[tuple[int, int, list[tuple[int, int]]]] = []
    clusters = {i: np.argwhere(labels == i) for i in range(1, n_nodes + 1)}

    def walk(start_node: int, r: int, c: int, prev: tuple[int, int]) -> None:
        path = [prev, (r, c)]
        while True:
            lab = int(labels[r, c])
            if lab:
                paths.append((start_node, lab, path))
                return
            if visited[r, c]:
                return
            visited[r, c] = True
            nxt = None
            for dr, dc in _NB8:
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not sk[rr, cc] or (rr, cc) == path[-2]:
                    continue
                if labels[rr, cc]:
                    if labels[rr, cc] != start_node or len(path) > 3:  # not straight back into the start
                        nxt = (rr, cc)
                        break
                elif not visited[rr, cc]:
                    nxt = (rr, cc)
            if nxt is None:
                return
            r, c = nxt
            path.append(nxt)

    for nid, pix in clusters.items():
        for r0, c0 in pix:
            for dr, dc in _NB8:
                r, c = r0 + dr, c0 + dc
                if 0 <= r < h and 0 <= c < w and sk[r, c] and not labels[r, c] and not visited[r, c]:
                    walk(nid, r, c, (int(r0), int(c0)))
    # closed loops without any junction: cut each at one pixel
    rest = sk & ~visited & ~node_px
    loop_labels, n_loops = ndimage.label(rest, structure=np.ones((3, 3)))
    for i in range(1, n_loops + 1):
        pix = np.argwhere(loop_labels == i)
        if len(pix) < 8:
            continue
        r0, c0 = map(int, pix[0])
        n_nodes += 1
        labels[r0, c0] = n_nodes
        clusters[n_nodes] = np.array([[r0, c0]])
        for dr, dc in _NB8:
            r, c = r0 + dr, c0 + dc
            if 0 <= r < h and 0 <= c < w and sk[r, c] and not labels[r, c] and not visited[r, c]:
                walk(n_nodes, r, c, (r0, c0))
                break
    return clusters, paths


#: Holes in the road smaller than this are gaps between drawn polygons, not traffic islands.
MIN_ISLAND_AREA_M2 = 10.0


def _fill_small_holes(road: np.ndarray, max_cells: float) -> np.ndarray:
    """The road mask with enclosed off-road specks (fewer than ``max_cells`` cells) filled in."""
    from scipy import ndimage

    holes, n = ndimage.label(~road)
    if n == 0:
        return road
    sizes = np.bincount(holes.ravel())
    border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    small = sizes < max_cells
    small[0] = False
    small[border] = False
    return road | small[holes]


def _inner_median(widths: np.ndarray) -> float:
    """Median of the middle half (the ends run into junction areas and read too wide)."""
    n = len(widths)
    inner = widths[n // 4: max(n // 4 + 1, 3 * n // 4)]
    return float(np.median(inner)) if len(inner) else float(np.median(widths))


#: A road not connected to any other and shorter than this is a speck of paint, not a road.
MIN_ISOLATED_ROAD_M = 10.0
#: A road is cut where its width departs from the running piece's width by more than this ...
WIDTH_CHANGE_M = 1.0
WIDTH_CHANGE_REL = 0.15
#: ... over at least this length; pieces are at least this long.
WIDTH_RUN_M = 15.0


def _width_breaks(xy: np.ndarray, widths: np.ndarray, margin_m: float) -> list[int]:
    """Indices along a centre line where the road width changes for good (none near the ends)."""
    from scipy.ndimage import median_filter

    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    total = s[-1]
    if total < 2 * WIDTH_RUN_M + 2 * margin_m:
        return []
    step = max(total / max(len(s) - 1, 1), 1e-6)
    w = median_filter(np.asarray(widths, float), size=max(3, int(3.0 / step) | 1), mode="nearest")
    breaks: list[int] = []
    run_start = int(np.searchsorted(s, margin_m))
    stop = int(np.searchsorted(s, total - margin_m))
    i = run_start
    while i < stop:
        j_ref = int(np.searchsorted(s, s[run_start] + WIDTH_RUN_M))
        ref = float(np.median(w[run_start:max(j_ref, run_start + 1)]))
        tol = max(WIDTH_CHANGE_M, WIDTH_CHANGE_REL * ref)
        j = int(np.searchsorted(s, s[i] + WIDTH_RUN_M))
        if j >= stop:
            break
        if s[i] - s[run_start] >= WIDTH_RUN_M and np.all(np.abs(w[i:j] - ref) > tol):
            breaks.append(i)
            run_start = i
        i += 1
    return breaks


def _simplify(xy: np.ndarray, tol_m: float) -> np.ndarray:
    """Douglas-Peucker on a world polyline, keeping both ends."""
    if len(xy) <= 2:
        return xy
    pts = np.round(xy * 1000).astype(np.int64).reshape(-1, 1, 2)
    out = cv2.approxPolyDP(pts.astype(np.float32), tol_m * 1000, False).reshape(-1, 2) / 1000.0
    out[0], out[-1] = xy[0], xy[-1]
    return out


def road_graph_from_mask(grid: OccupancyGrid, road: np.ndarray | None = None,
                         junction_names: dict[str, np.ndarray] | None = None,
                         simplify_m: float = 0.25) -> RoadGraph:
    """Centre lines of the road region (skeleton) as a graph of nodes and segments with widths.

    Spurs the skeleton grows at road ends and corners are pruned; junction clusters closer than
    the roads are wide are merged; ``junction_names`` (name -> world xy) names the nearest nodes.
    """
    road = grid.drivable() if road is None else np.asarray(road, bool)
    res = grid.resolution_m
    road = _fill_small_holes(road, MIN_ISLAND_AREA_M2 / (res * res))
    dist_px = cv2.distanceTransform(road.astype(np.uint8), cv2.DIST_L2, 5)
    clusters, paths = _skeleton_graph(road)
    if not paths:
        raise CosimError("the road region has no centre line to build a net from (is it empty or tiny?)")
    centre = {i: grid.cell_to_world(pix.mean(axis=0)) for i, pix in clusters.items()}
    half_w = {i: float(max(dist_px[tuple(p)] for p in pix)) * res for i, pix in clusters.items()}

    # union-find over node clusters to merge close junctions
    parent = {i: i for i in clusters}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    segs = []
    for a, b, path in paths:
        rc = np.array(path, float)
        xy = grid.cell_to_world(rc)
        length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
        # a road n cells wide has its centre cell ~(n + 1) / 2 cells from the nearest off-road cell
        widths = res * (2.0 * np.array([dist_px[int(r), int(c)] for r, c in path]) - 1.0)
        segs.append([a, b, xy, length, _inner_median(widths), widths])
    deg = {i: 0 for i in clusters}
    for a, b, *_ in segs:
        deg[a] += 1
        deg[b] += 1
    # prune spurs: short segments to a dead end, shorter than the road is wide
    changed = True
    while changed:
        changed = False
        for s in list(segs):
            a, b, xy, length, width, _ = s
            for end, other in ((a, b), (b, a)):
                if deg[end] == 1 and deg[other] >= 3 and length < max(width, 2 * half_w[other]) + 1.0:
                    segs[:] = [t for t in segs if t is not s]  # by identity (entries hold arrays)
                    deg[a] -= 1
                    deg[b] -= 1
                    changed = True
                    break
            if changed:
                break
    # specks: a road on its own shorter than a car could use
    for seg in [x for x in segs if deg[x[0]] == 1 and deg[x[1]] == 1 and x[3] < MIN_ISOLATED_ROAD_M]:
        segs[:] = [t for t in segs if t is not seg]  # by identity (entries hold arrays)
        deg[seg[0]] -= 1
        deg[seg[1]] -= 1
    # a road whose width changes along it is cut where it changes: each piece gets its own lanes
    split_nodes: set[int] = set()
    next_id = max(clusters) + 1
    for seg in list(segs):
        a, b, xy, length, width, widths = seg
        cuts = _width_breaks(xy, widths, margin_m=max(half_w[a], half_w[b]) + 2.0)
        if not cuts:
            continue
        segs[:] = [t for t in segs if t is not seg]  # by identity (entries hold arrays)
        bounds = [0, *cuts, len(xy) - 1]
        ends = [a]
        for i in cuts:
            clusters[next_id] = np.array([grid.world_to_cell(xy[i])])
            centre[next_id] = xy[i]
            half_w[next_id] = 0.5 * float(widths[i])
            parent[next_id] = next_id
            deg[next_id] = 2
            split_nodes.add(next_id)
            ends.append(next_id)
            next_id += 1
        ends.append(b)
        for k in range(len(bounds) - 1):
            i0, i1 = bounds[k], bounds[k + 1]
            piece = xy[i0:i1 + 1]
            segs.append([ends[k], ends[k + 1], piece, float(np.linalg.norm(np.diff(piece, axis=0), axis=1).sum()),
                         _inner_median(widths[i0:i1 + 1]), widths[i0:i1 + 1]])
    # merge junction clusters joined by a segment shorter than their road width
    for a, b, xy, length, width, _ in list(segs):
        if a != b and deg[a] >= 3 and deg[b] >= 3 and length < max(half_w[a], half_w[b]) * 2.0:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[rb] = ra
    groups: dict[int, list[int]] = {}
    for i in clusters:
        groups.setdefault(find(i), []).append(i)
    graph = RoadGraph()
    node_of: dict[int, str] = {}
    used = {find(a) for a, b, *_ in segs} | {find(b) for a, b, *_ in segs}
    k = 0
    for root, members in sorted(groups.items()):
        if root not in used:
            continue
        xy = np.mean([centre[m] for m in members], axis=0)
        d = sum(deg[m] for m in members)
        nid = f"n{k}"
        k += 1
        kind = "end" if d <= 1 else ("split" if all(m in split_nodes for m in members) else "junction")
        graph.nodes[nid] = RoadNode(nid, xy, kind)
        for m in members:
            node_of[m] = nid
    k = 0
    for a, b, xy, length, width, _ in segs:
        u, v = node_of[find(a)], node_of[find(b)]
        if u == v and length < 4 * width:
            continue  # a tiny loop inside a merged junction
        pts = _simplify(xy, simplify_m)
        pts = np.concatenate([[graph.nodes[u].xy], pts[1:-1], [graph.nodes[v].xy]])
        sid = f"r{k}"
        k += 1
        graph.segments[sid] = RoadSegment(sid, u, v, pts, width)
    # the skeleton stops half a road width short of an open road end: reach out to the end
    for node in graph.nodes.values():
        if node.kind != "end":
            continue
        seg = next((sg for sg in graph.segments.values() if node.id in (sg.u, sg.v)), None)
        if seg is None:
            continue
        xy = seg.xy if seg.v == node.id else seg.xy[::-1]
        d = xy[-1] - xy[-2]
        d = d / max(float(np.linalg.norm(d)), 1e-9)
        step = 0.0
        while step < seg.width_m and grid.lookup(xy[-1] + (step + res) * d, outside=0) != 0 and \
                road[tuple(np.clip(grid.world_to_cell(xy[-1] + (step + res) * d), 0, np.array(road.shape) - 1))]:
            step += res
        node.xy = xy[-1] + step * d
        if seg.v == node.id:
            seg.xy[-1] = node.xy
        else:
            seg.xy[0] = node.xy
    # a road that starts and ends at the same node (a loop) gets a mid node: SUMO needs from != to
    for sid in [s for s, seg in graph.segments.items() if seg.u == seg.v]:
        seg = graph.segments[sid]
        mid = _point_at_fraction(seg.xy, 0.5)
        split_segment(graph, sid, mid, kind="split")
    # a node between exactly two roads is not a junction: join them
    for nid in list(graph.nodes):
        _dissolve_if_pass_through(graph, nid)
    if junction_names:
        _name_nodes(graph, junction_names)
    return graph


def _point_at_fraction(xy: np.ndarray, f: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = f * s[-1]
    return np.array([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])])


def _project(xy: np.ndarray, p: np.ndarray) -> tuple[float, float, int, np.ndarray]:
    """(distance to polyline, arc length of the foot, segment index, foot point)."""
    a, b = xy[:-1], xy[1:]
    d = b - a
    l2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
    t = np.clip(np.sum((p - a) * d, axis=1) / l2, 0.0, 1.0)
    foot = a + t[:, None] * d
    dist = np.linalg.norm(foot - p, axis=1)
    i = int(np.argmin(dist))
    seglen = np.sqrt(l2)
    s = float(seglen[:i].sum() + t[i] * seglen[i])
    return float(dist[i]), s, i, foot[i]


def _straight_point_near(xy: np.ndarray, s_target: float, reach: float = 0.25, window_m: float = 8.0) -> np.ndarray:
    """The point within ``reach`` (share of the length) of arc length ``s_target`` where the road is straightest.

    Cutting a road in a bend leaves netconvert a sharp turn at the new junction.
    """
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    heading = np.unwrap(np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0])))
    turn = np.abs(np.diff(heading))                     # at inner vertices 1..N-2
    s_turn = s[1:-1]
    lo, hi = max(window_m, s_target - reach * total), min(total - window_m, s_target + reach * total)
    if hi <= lo:
        return _point_at_fraction(xy, s_target / total)
    cands = np.arange(lo, hi + 1e-9, 1.0)
    score = [float(turn[np.abs(s_turn - c) <= window_m].sum()) + 1e-3 * abs(c - s_target) for c in cands]
    c = float(cands[int(np.argmin(score))])
    return _point_at_fraction(xy, c / total)


def split_segment(graph: RoadGraph, sid: str, at_xy: np.ndarray, kind: str = "split") -> str:
    """Split road ``sid`` at the point nearest ``at_xy``; returns the new node's id."""
    seg = graph.segments.pop(sid)
    _, _, i, foot = _project(seg.xy, np.asarray(at_xy, float))
    nid = f"{sid}_split"
    n = 0
    while nid in graph.nodes:
        n += 1
        nid = f"{sid}_split{n}"
    graph.nodes[nid] = RoadNode(nid, foot, kind)
    first = np.concatenate([seg.xy[: i + 1], [foot]])
    second = np.concatenate([[foot], seg.xy[i + 1:]])
    graph.segments[f"{sid}a"] = RoadSegment(f"{sid}a", seg.u, nid, first, seg.width_m, seg.speed_mps)
    graph.segments[f"{sid}b"] = RoadSegment(f"{sid}b", nid, seg.v, second, seg.width_m, seg.speed_mps)
    return nid


def _dissolve_if_pass_through(graph: RoadGraph, nid: str) -> None:
    node = graph.nodes[nid]
    if node.kind in ("split", "crossing") or node.tls or node.stop:
        return
    touching = [s for s in graph.segments.values() if nid in (s.u, s.v)]
    if len(touching) != 2 or touching[0].id == touching[1].id:
        return
    s1, s2 = touching
    if s1.u == s1.v or s2.u == s2.v:
        return
    a = s1.xy if s1.v == nid else s1.xy[::-1]
    start = s1.u if s1.v == nid else s1.v
    b = s2.xy if s2.u == nid else s2.xy[::-1]
    end = s2.v if s2.u == nid else s2.u
    if start == end:
        return  # would make a loop onto one node
    if s1.speed_mps != s2.speed_mps or abs(s1.width_m - s2.width_m) > WIDTH_CHANGE_REL * max(s1.width_m, s2.width_m):
        return  # a real change of the road: keep the node
    del graph.segments[s1.id], graph.segments[s2.id]
    merged = RoadSegment(s1.id, start, end, np.concatenate([a, b[1:]]),
                         float((s1.width_m * s1.length_m() + s2.width_m * s2.length_m())
                               / max(s1.length_m() + s2.length_m(), 1e-9)), s1.speed_mps)
    graph.segments[merged.id] = merged
    del graph.nodes[nid]


def _name_nodes(graph: RoadGraph, names: dict[str, np.ndarray], reach_m: float = 15.0) -> None:
    ids = list(graph.nodes)
    for name, xy in names.items():
        d = [float(np.linalg.norm(graph.nodes[i].xy - xy)) for i in ids]
        if not d:
            return
        j = int(np.argmin(d))
        if d[j] <= reach_m and name not in graph.nodes and ids[j].startswith("n"):
            node = graph.nodes.pop(ids[j])
            node.id = name
            graph.nodes[name] = node
            for s in graph.segments.values():
                s.u = name if s.u == ids[j] else s.u
                s.v = name if s.v == ids[j] else s.v
            ids[j] = name


# --------------------------------------------------------------------------- marks on the road graph
def _nearest_segment(graph: RoadGraph, p: np.ndarray) -> tuple[RoadSegment, float, float, np.ndarray]:
    best = None
    for seg in graph.segments.values():
        d, s, _, foot = _project(seg.xy, p)
        if best is None or d < best[1]:
            best = (seg, d, s, foot)
    assert best is not None
    return best


def _approach(graph: RoadGraph, polygon_xy: np.ndarray, heading_deg: float | None,
              junction: str | None) -> tuple[RoadSegment, str, bool]:
    """The road a light/stop polygon lies on, the node it approaches, and whether that is u -> v.

    Right-hand traffic: the polygon lies on the right of the direction of travel. ``heading_deg``
    (the approach direction, CCW from +x) overrides that guess when given.
    """
    c = np.asarray(polygon_xy, float).mean(axis=0)
    seg, _, s, foot = _nearest_segment(graph, c)
    _, _, i, _ = _project(seg.xy, c)
    tangent = seg.xy[i + 1] - seg.xy[i]
    tangent = tangent / max(np.linalg.norm(tangent), 1e-9)
    if heading_deg is not None:
        h = math.radians(heading_deg)
        forward = float(np.dot(tangent, [math.cos(h), math.sin(h)])) > 0
    else:
        right = np.array([tangent[1], -tangent[0]])
        forward = float(np.dot(c - foot, right)) > 0
    target = seg.v if forward else seg.u
    if junction and junction in graph.nodes and junction in (seg.u, seg.v):
        target = junction
        forward = seg.v == junction
    return seg, target, forward


def place_marks(graph: RoadGraph, crosswalks: Sequence[np.ndarray], lights: Sequence[tuple[np.ndarray, float | None, str | None]],
                stops: Sequence[tuple[np.ndarray, float | None, str | None]],
                speed_zones: Sequence[tuple[np.ndarray, float]] = ()) -> list[tuple[str, str]]:
    """Put crossings, signals, stop signs and speed zones on the graph; returns (node, directed edge) per light.

    A speed zone splits its road where the zone begins and ends; the piece between gets the limit.

    A mark within :data:`MARK_JUNCTION_REACH_M` of a junction goes to it; a farther one gets a split
    node (a mid-block crossing, or a signal / stop line just past the mark).
    """
    def place(poly: np.ndarray, heading: float | None, junction: str | None) -> tuple[str, np.ndarray]:
        poly = np.asarray(poly, float)
        seg, node, forward = _approach(graph, poly, heading, junction)
        named = junction is not None and node == junction
        if not named and (graph.nodes[node].kind == "end"
                          or _distance_along_to_node(seg, poly, node) > MARK_JUNCTION_REACH_M):
            node = _split_past(graph, seg, poly, forward)
        return node, poly.mean(axis=0)

    light_nodes = []
    for poly, heading, junction in lights:
        node, c = place(poly, heading, junction)
        graph.nodes[node].tls = True
        light_nodes.append((node, c))
    stop_nodes = []
    for poly, heading, junction in stops:
        node, c = place(poly, heading, junction)
        graph.nodes[node].stop = True
        stop_nodes.append((node, c))
    cross_at: list[tuple[str, np.ndarray, float]] = []
    for poly in crosswalks:
        poly = np.asarray(poly, float)
        c = poly.mean(axis=0)
        seg, _, s, _ = _nearest_segment(graph, c)
        depth = _polygon_depth_along(seg, poly)
        to_u, to_v = s, seg.length_m() - s
        near_node, gap = (seg.u, to_u) if to_u <= to_v else (seg.v, to_v)
        # SUMO puts a junction's crossings at the edge of its box. A signalised junction takes the
        # crosswalks near it (they get pedestrian phases); elsewhere a crosswalk drawn away from the
        # box gets its own node, where it is drawn
        box = max(0.5 * x.width_m for x in graph.segments.values() if near_node in (x.u, x.v))
        gap -= 0.5 * depth + box
        limit = TLS_CROSSWALK_GAP_M if graph.nodes[near_node].tls else CROSSWALK_JUNCTION_GAP_M
        if graph.nodes[near_node].kind == "end" or gap > limit:
            node = split_segment(graph, seg.id, c)
            graph.nodes[node].kind = "crossing"
            cross_at.append((node, c + 0.5 * depth * _tangent_at(graph, node, c), max(depth, 2.0)))
        else:
            cross_at.append((near_node, c, max(depth, 2.0)))

    for poly, limit_kmh in speed_zones:
        poly = np.asarray(poly, float)
        seg, _, _, _ = _nearest_segment(graph, poly.mean(axis=0))
        length = seg.length_m()
        ss = [_project(seg.xy, p)[1] for p in poly]
        s0, s1 = max(min(ss), 0.0), min(max(ss), length)
        if s1 - s0 < 1.0:
            continue
        piece = seg.id
        if s1 < length - 0.5:
            split_segment(graph, piece, _point_at_fraction(seg.xy, s1 / length))
            piece = f"{piece}a"
        if s0 > 0.5:
            cur = graph.segments[piece]
            split_segment(graph, piece, _point_at_fraction(cur.xy, s0 / cur.length_m()))
            piece = f"{piece}b"
        graph.segments[piece].speed_mps = float(limit_kmh) / 3.6
    # long roads in pieces: netconvert offsets lanes from one centre line per edge, which fails on
    # long winding edges (lane shapes cut corners); pieces keep every lane on its road
    for sid in list(graph.segments):
        seg = graph.segments[sid]
        n = int(math.ceil(seg.length_m() / MAX_EDGE_LENGTH_M))
        piece = sid
        for k in range(1, n):
            cur = graph.segments[piece]
            split_segment(graph, piece, _straight_point_near(cur.xy, cur.length_m() / (n - k + 1)))
            piece = f"{piece}b"
    # edge ids only now: later splits rename roads
    for node, c, width in cross_at:
        graph.crossings.append((node, _edge_into(graph, node, c).lstrip("-"), width))
    for node, c in stop_nodes:
        graph.stop_edges.add(_edge_into(graph, node, c))
    return [(node, _edge_into(graph, node, c)) for node, c in light_nodes]


def _tangent_at(graph: RoadGraph, node: str, near_xy: np.ndarray) -> np.ndarray:
    """Unit direction, away from ``node``, of a road leaving it (used to pick one side of a split node)."""
    seg = next(s for s in graph.segments.values() if s.u == node)
    d = seg.xy[1] - seg.xy[0]
    return d / max(float(np.linalg.norm(d)), 1e-9)


def _edge_into(graph: RoadGraph, node: str, near_xy: np.ndarray) -> str:
    """The directed SUMO edge id entering ``node`` on the road nearest ``near_xy`` (right-hand traffic)."""
    best = None
    for seg in graph.segments.values():
        if node not in (seg.u, seg.v):
            continue
        d, _, i, foot = _project(seg.xy, near_xy)
        if best is None or d < best[0]:
            tangent = seg.xy[i + 1] - seg.xy[i]
            right = np.array([tangent[1], -tangent[0]])
            on_right = float(np.dot(near_xy - foot, right)) >= 0  # right of u -> v
            if seg.u == seg.v:
                eid = seg.id if on_right else f"-{seg.id}"
            else:
                eid = seg.id if seg.v == node else f"-{seg.id}"
            best = (d, eid)
    if best is None:
        raise CosimError(f"internal: node {node} has no road")
    return best[1]


def _distance_along_to_node(seg: RoadSegment, poly: np.ndarray, node: str) -> float:
    """Gap between the polygon and ``node`` along the road (0 when the polygon touches it)."""
    ss = [_project(seg.xy, p)[1] for p in poly]
    length = seg.length_m()
    return max(0.0, min(ss)) if node == seg.u else max(0.0, length - max(ss))


def _polygon_depth_along(seg: RoadSegment, poly: np.ndarray) -> float:
    ss = [_project(seg.xy, p)[1] for p in poly]
    return float(max(ss) - min(ss))


def _split_past(graph: RoadGraph, seg: RoadSegment, poly: np.ndarray, forward: bool) -> str:
    ss = [_project(seg.xy, p)[1] for p in poly]
    length = seg.length_m()
    s_split = min(max(ss) + 1.0, length - 0.5) if forward else max(min(ss) - 1.0, 0.5)
    return split_segment(graph, seg.id, _point_at_fraction(seg.xy, s_split / length))


# --------------------------------------------------------------------------- road graph -> SUMO net
def _fmt(xy: np.ndarray) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in xy)


def write_plain_xml(graph: RoadGraph, folder: Path, sidewalks: bool = True) -> tuple[Path, Path, Path]:
    """netconvert plain XML (nodes, edges, connections with crossings) of a road graph."""
    folder.mkdir(parents=True, exist_ok=True)
    nod = ['<nodes>']
    for n in graph.nodes.values():
        if n.tls:
            typ = "traffic_light"
        elif n.stop:
            typ = "priority_stop"
        elif n.kind == "end":
            typ = "dead_end"
        else:
            typ = "priority"
        nod.append(f'    <node id="{n.id}" x="{n.xy[0]:.3f}" y="{n.xy[1]:.3f}" type="{typ}"/>')
    nod.append("</nodes>")
    edg = ['<edges>']
    for s in graph.segments.values():
        for eid, u, v, xy in ((s.id, s.u, s.v, s.xy), (f"-{s.id}", s.v, s.u, s.xy[::-1])):
            prio = 1 if eid in graph.stop_edges else 2
            side = f' sidewalkWidth="{SIDEWALK_WIDTH_M:.2f}"' if sidewalks else ""
            edg.append(f'    <edge id="{eid}" from="{u}" to="{v}" priority="{prio}" numLanes="{s.lanes_per_direction}" '
                       f'speed="{s.speed_mps:.3f}" width="{s.lane_width_m:.3f}" spreadType="right"'
                       f'{side} shape="{_fmt(xy)}"/>')
    edg.append("</edges>")
    con = ['<connections>']
    for node, sid, width in graph.crossings:
        con.append(f'    <crossing node="{node}" edges="{sid} -{sid}" priority="true" width="{min(width, 6.0):.2f}"/>')
    con.append("</connections>")
    paths_out = (folder / "net.nod.xml", folder / "net.edg.xml", folder / "net.con.xml")
    for p, lines in zip(paths_out, (nod, edg, con)):
        p.write_text("\n".join(lines) + "\n")
    return paths_out


#: netconvert options for nets built from drawings (our world frame kept as is).
NETCONVERT_PLAIN_OPTIONS = (
    "--offset.disable-normalization", "true",
    "--no-turnarounds.except-deadend", "true",
    "--walkingareas", "true",
    "--junctions.corner-detail", "5",
    "--tls.default-type", "static",
    # the seed's lights change every ~10 s (9.9 s red, 10 s green): a 20 s cycle where crossings allow it
    "--tls.cycle.time", "20",
    "--default.sidewalk-width", f"{SIDEWALK_WIDTH_M}",
)


def link_light_zones(net, zones: Sequence[Zone], light_edges: Sequence[tuple[str, str]]) -> list[Zone]:
    """Light zones with tls id and link index filled in (zone k of ``zones`` goes with ``light_edges[k]``)."""
    from dataclasses import replace

    lights = _light_links(net)
    out = []
    for z, (node, edge_id) in zip(zones, light_edges):
        try:
            edge = net.getEdge(edge_id)
        except KeyError:
            raise CosimError(f"light zone {z.name!r}: the net has no edge {edge_id} (internal error)") from None
        c = np.asarray(z.polygon_xy_m, float).mean(axis=0) if z.polygon_xy_m else None
        cands = [l for l in edge.getLanes() if l.getID() in lights]
        if not cands:
            raise CosimError(f"light zone {z.name!r}: junction {node} has no signal on edge {edge_id}")
        if c is not None:
            cands.sort(key=lambda l: _project(np.asarray(l.getShape(), float), c)[0])
        tls_id, link_index = lights[cands[0].getID()]
        out.append(replace(z, tls_id=tls_id, link_index=link_index))
    return out


# --------------------------------------------------------------------------- drawn map import
def _project_relative(p: Path) -> str:
    from cosim import paths

    try:
        return Path(p).resolve().relative_to(paths.PROJECT_ROOT.resolve()).as_posix()
    except ValueError:
        return Path(p).resolve().as_posix()


@dataclass
class DrawingImportResult:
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

    def report_lines(self) -> list[str]:
        g = self.grid
        lights = [z for z in g.zones if z.code == Code.TRAFFIC_LIGHT]
        return [
            f"grid: {self.map_dir}  {g.width} x {g.height} cells at {g.resolution_m} m, {len(g.zones)} zones",
            f"net:  {self.net_file}  ({self.graph_nodes} nodes, {self.graph_roads} two-way roads; "
            f"netconvert {self.netconvert_s:.2f} s)",
            "light zones: " + (", ".join(f"{z.name} -> {z.tls_id}:{z.link_index}" for z in lights) or "none"),
            f"lane coverage: {100 * self.lane_coverage:.1f} % of road cells within a lane width of a lane centre "
            f"({100 * self.lane_surface_coverage:.1f} % on a lane's surface); "
            f"{100 * self.lanes_on_road:.1f} % of the lanes' surface on the drawn road",
            *("lint: " + s for s in self.lint.lines()),
            f"total {self.total_s:.2f} s",
        ]


def import_drawing(folder: str | Path, name: str, *, out_root: str | Path | None = None,
                   maps_dir: str | Path | None = None, nets_dir: str | Path | None = None) -> DrawingImportResult:
    """Drawn map (``folder/drawing.json`` + image) -> ``<root>/maps/NAME`` grid and ``<root>/sumo_nets/NAME`` net.

    ``out_root`` defaults to the project root; ``maps_dir`` / ``nets_dir`` override its two folders.

    The grid is the drawing's own raster (cosim.world.drawn); the net comes from the road region's
    centre lines. Light zones of the grid are linked to the net's signals and grid.json re-saved.
    """
    import time

    from cosim import paths
    from cosim.world.drawn import DRAWING_JSON, load_drawing, rasterise_drawing

    t0 = time.perf_counter()
    if not name or any(c in name for c in "/\\ ") or name.startswith("."):
        raise CosimError(f"--name {name!r}: use a plain folder name (letters, digits, - or _)")
    folder = Path(folder)
    drawing = load_drawing(folder)
    grid = rasterise_drawing(drawing)
    grid.name = name
    road = grid.codes != Code.OFF_ROAD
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
        [(world(p), p.limit_kmh) for p in drawing.speed_limits])
    root = Path(out_root) if out_root is not None else paths.PROJECT_ROOT
    nets_dir = Path(nets_dir) if nets_dir is not None else root / "sumo_nets"
    maps_dir = Path(maps_dir) if maps_dir is not None else root / "maps"
    nets_dir.mkdir(parents=True, exist_ok=True)
    maps_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".import-{name}-", dir=nets_dir) as tmp_s:
        tmp = Path(tmp_s)
        net_dir = tmp / "net"
        net_dir.mkdir()
        write_plain_xml(graph, net_dir)  # kept next to the net: the editable source of it
        t_nc = time.perf_counter()
        log = run_netconvert(["--node-files", str(net_dir / "net.nod.xml"), "--edge-files", str(net_dir / "net.edg.xml"),
                              "--connection-files", str(net_dir / "net.con.xml"), *NETCONVERT_PLAIN_OPTIONS],
                             net_dir / f"{name}.net.xml", what=f"net of the drawing {folder}")
        netconvert_s = time.perf_counter() - t_nc
        (net_dir / "netconvert.log").write_text(log)
        net = read_net(net_dir / f"{name}.net.xml")
        by_name = {z.name: z for z in grid.zones}
        linked = link_light_zones(net, [by_name[p.id] for p in light_polys], light_edges)
        linked_by_index = {z.index: z for z in linked}
        grid.zones = [linked_by_index.get(z.index, z) for z in grid.zones]
        coverage = lane_coverage(grid, net, road_mask=road)
        surface = lane_coverage(grid, net, road_mask=road, reach_lane_widths=0.5)
        on_road = lanes_on_road(grid, net, road_mask=road)
        lint = lint_net(net)
        grid.source.update({"net": f"sumo_nets/{name}/{name}.net.xml", "lane_coverage": round(coverage, 4),
                            "lane_surface_coverage": round(surface, 4), "lanes_on_road": round(on_road, 4),
                            "lint": lint.to_json()})
        (net_dir / "import.json").write_text(json.dumps({
            "source": _project_relative(folder), "lane_coverage": coverage, "lane_surface_coverage": surface,
            "lanes_on_road": on_road, "lint": lint.to_json(),
            "nodes": len(graph.nodes), "roads": len(graph.segments)}, indent=1))
        map_build = tmp / "map"
        map_build.mkdir()
        target_map = maps_dir / name
        same_folder = target_map.resolve() == folder.resolve()
        if not same_folder:
            shutil.copy2(folder / DRAWING_JSON, map_build / DRAWING_JSON)
            if drawing.image:
                shutil.copy2(folder / drawing.image, map_build / drawing.image)
        grid.save(map_build)
        copy_tree_atomic(net_dir, nets_dir / name)
        if same_folder:  # the drawing lives in the map folder: rewrite the grid files in place
            for f in map_build.iterdir():
                os.replace(f, target_map / f.name)
        else:
            copy_tree_atomic(map_build, target_map)
    return DrawingImportResult(name=name, net_file=nets_dir / name / f"{name}.net.xml", map_dir=target_map, grid=grid,
                               lint=lint, lane_coverage=coverage, lane_surface_coverage=surface, lanes_on_road=on_road,
                               graph_nodes=len(graph.nodes),
                               graph_roads=len(graph.segments), netconvert_s=netconvert_s,
                               total_s=time.perf_counter() - t0)
