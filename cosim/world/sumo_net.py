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

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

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
                   timeout_s: float = 600.0) -> str:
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
        os.replace(tmp_net, out_file)
    return log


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


def _proj(georef: dict[str, Any]):
    if georef.get("kind") != "sumo_proj":
        raise CosimError(f"georeference kind {georef.get('kind')!r} is not 'sumo_proj'")
    try:
        import pyproj
    except ImportError as e:  # pragma: no cover - dependency
        raise MissingPartError("pyproj is needed to convert SUMO net metres to lat/lon: pip install pyproj") from e
    return pyproj.Proj(georef["proj_parameter"])


def sumo_proj_xy_to_lonlat(georef: dict[str, Any], xy: np.ndarray) -> np.ndarray:
    """World (net) metres (..., 2) -> (lon, lat) degrees (..., 2), exactly as SUMO projects."""
    xy = np.asarray(xy, dtype=float)
    ox, oy = georef["net_offset_m"]
    lon, lat = _proj(georef)(xy[..., 0] - ox, xy[..., 1] - oy, inverse=True)
    return np.stack([lon, lat], axis=-1)


def sumo_proj_lonlat_to_xy(georef: dict[str, Any], lonlat: np.ndarray) -> np.ndarray:
    """(lon, lat) degrees (..., 2) -> world (net) metres (..., 2)."""
    ll = np.asarray(lonlat, dtype=float)
    ox, oy = georef["net_offset_m"]
    x, y = _proj(georef)(ll[..., 0], ll[..., 1])
    return np.stack([np.asarray(x) + ox, np.asarray(y) + oy], axis=-1)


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
    lint = NetLint(car_edges=len(edges), car_length_m=float(sum(e.getLength() for e in edges)))
    if edges:
        big = largest_component_edges(net)
        lint.largest_component_share = float(sum(e.getLength() for e in big) / max(lint.car_length_m, 1e-9))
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
def lane_coverage(grid: OccupancyGrid, net, road_mask: np.ndarray | None = None) -> float:
    """Share of road cells lying within a lane's width of some vehicle lane's centre line.

    ``road_mask`` defaults to the grid's drivable cells. The check that a net built from a drawing
    covers the drawn roads.
    """
    if isinstance(net, (str, Path)):
        net = read_net(net)
    mask = grid.drivable() if road_mask is None else np.asarray(road_mask, bool)
    n_road = int(mask.sum())
    if n_road == 0:
        return 0.0
    near = np.zeros(grid.shape, np.uint8)
    paint_grid = OccupancyGrid(codes=near, resolution_m=grid.resolution_m, origin_xy_m=grid.origin_xy_m)
    painter = _Painter(paint_grid)
    for e in _car_edges(net, internal=True):
        for lane in e.getLanes():
            if is_car_lane(lane):
                # within one lane width of the centre line = a band two lane widths wide
                painter.polyline(np.asarray(lane.getShape()), 2.0 * lane.getWidth(), 1)
    return float((paint_grid.codes[mask] > 0).sum() / n_road)


def iter_car_lanes(net) -> Iterable:
    for e in _car_edges(net, internal=False):
        for lane in e.getLanes():
            if is_car_lane(lane):
                yield lane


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
