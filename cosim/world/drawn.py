"""Drawn maps: an image plus an annotation file (``drawing.json``) of polygons, rasterised to a grid.

Annotation format (``format: "gnc-cosim-drawing"``, ``format_version: 1``)::

    {
      "format": "gnc-cosim-drawing", "format_version": 1,
      "name": "campus",
      "image": "map.png",                      # optional; must have size_px when present
      "size_px": {"width": W, "height": H},
      "scale": {"metres_per_pixel": 0.2}       # a sketch, or
             | {"two_points": [{"px": [col, row], "lat_deg": .., "lon_deg": ..}, {..}]}
             | both (metres_per_pixel is the scale; the points must agree within 1 %
               and give the georeference),
      "anchor": {"px": [col, row], "lat_deg": .., "lon_deg": ..},   # optional georeference
                                               # of a sketch (local tangent plane)
      "roads":          [{"id": "..", "polygon": [[col, row], ...],
                          "holes": [[[col, row], ...], ...]}, ...],     # holes optional
      "crosswalks":     [...], "traffic_lights": [...], "stop_signs": [...],
      "speed_limits":   [{"id": "..", "limit_kmh": 10, "polygon": [...]}, ...],
      "gps_breakups":   [...],
      "buildings":      [{"id": "..", "polygon": [...], "height_m": 40}, ...]   # not rasterised
      "junctions":      [{"id": "..", "px": [col, row]}, ...]                  # optional hints
    }

Every polygon entry needs a unique ``id`` (used as the zone name); other keys
(``name``, ``junction``, ``approach_heading_deg``, ``width_m``,
``centre_line``, ...) are kept in :attr:`DrawnPolygon.extra` for the tools
that use them (the SUMO net builder ties a light to ``junction``).

Pixel convention: ``[col, row]``, **0-based**, integer values at pixel centres,
row 0 at the top of the image. World frame (metres, y up)::

    x = col * s,    y = (H - 1 - row) * s

so the centre of pixel (col 0, row 0) is at (0, (H-1)*s) and the centre of the
bottom-left pixel at (0, 0); this is the seed's ``m_world`` frame with 0-based
indices. The grid has one cell per pixel: resolution ``s``, origin (0, (H-1)*s).

Rasterisation (same rule as the seed): a pixel is in a polygon when its centre is
inside or on the boundary (a road's holes are cut out of that road polygon, their
edges included); roads are the union of road polygons (code 1); then
each mark polygon writes its code on road pixels, in the order crosswalks (2),
traffic lights (3), stop signs (4), speed limits (7), GPS breakups (6) last, and
later polygons win where marks overlap. A mark that covers no road pixel is an
error naming it. Each mark polygon becomes one :class:`~cosim.world.grid.Zone`
(``zone_index`` holds the zone of the mark that won each pixel).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cosim.errors import CosimError
from cosim.world import georef as georef_mod
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.raster import polygon_mask

DRAWING_JSON = "drawing.json"
FORMAT_NAME = "gnc-cosim-drawing"
FORMAT_VERSION = 1

#: Mark classes in paint order, with their occupancy code (GPS breakups last).
MARK_CLASSES: tuple[tuple[str, Code], ...] = (
    ("crosswalks", Code.CROSSWALK),
    ("traffic_lights", Code.TRAFFIC_LIGHT),
    ("stop_signs", Code.STOP_SIGN),
    ("speed_limits", Code.SPEED_LIMIT),
    ("gps_breakups", Code.GPS_BREAKUP),
)
POLYGON_CLASSES: tuple[str, ...] = ("roads",) + tuple(c for c, _ in MARK_CLASSES) + ("buildings",)
_TOP_LEVEL_KEYS = {"format", "format_version", "name", "image", "size_px", "scale", "anchor", "junctions",
                   "description", "pixel_convention"} | set(POLYGON_CLASSES)
#: How far (relative) metres_per_pixel and a two-point scale may disagree when both are given.
SCALE_AGREEMENT_REL = 0.01


class DrawingError(CosimError):
    """A drawn map's annotation is malformed or inconsistent; the message names the file and entry."""


@dataclass
class DrawnPolygon:
    """One annotated polygon: ``points_px`` (k, 2) [col, row], 0-based pixel coordinates."""

    kind: str
    id: str
    points_px: np.ndarray
    limit_kmh: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    #: holes cut out of this polygon (roads only: a roundabout's island, a courtyard), each (k, 2)
    holes_px: list[np.ndarray] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {"id": self.id}
        if self.limit_kmh is not None:
            d["limit_kmh"] = self.limit_kmh
        d.update(self.extra)
        d["polygon"] = [[_num(c), _num(r)] for c, r in self.points_px]
        if self.holes_px:
            d["holes"] = [[[_num(c), _num(r)] for c, r in h] for h in self.holes_px]
        return d

    def mask(self, shape: tuple[int, int]) -> np.ndarray:
        """Pixels of the polygon minus its holes (a pixel centre on a hole's edge belongs to the hole)."""
        m = polygon_mask(self.points_px, shape)
        for h in self.holes_px:
            m &= ~polygon_mask(h, shape)
        return m


def _num(v: float) -> float | int:
    """Integers stay integers in JSON (smaller, exact); others keep 4 decimals of a pixel."""
    f = round(float(v), 4)
    return int(f) if f.is_integer() else f


@dataclass
class TwoPoint:
    px: tuple[float, float]
    lat_deg: float
    lon_deg: float


@dataclass
class Drawing:
    """A drawn map's annotation in memory. ``folder`` is where it was read from (for the image)."""

    name: str
    width_px: int
    height_px: int
    metres_per_pixel: float
    roads: list[DrawnPolygon] = field(default_factory=list)
    crosswalks: list[DrawnPolygon] = field(default_factory=list)
    traffic_lights: list[DrawnPolygon] = field(default_factory=list)
    stop_signs: list[DrawnPolygon] = field(default_factory=list)
    speed_limits: list[DrawnPolygon] = field(default_factory=list)
    gps_breakups: list[DrawnPolygon] = field(default_factory=list)
    buildings: list[DrawnPolygon] = field(default_factory=list)
    two_points: list[TwoPoint] | None = None
    #: metres_per_pixel was given explicitly (False: derived from two_points)
    scale_given: bool = True
    anchor: TwoPoint | None = None
    junctions: list[dict[str, Any]] = field(default_factory=list)
    image: str | None = None
    description: str = ""
    folder: Path | None = None

    # -- transform -----------------------------------------------------------
    def pixel_to_world(self, px: np.ndarray) -> np.ndarray:
        """[col, row] (..., 2) -> world [x, y] (..., 2): x = col*s, y = (H-1-row)*s."""
        p = np.asarray(px, dtype=float)
        s = self.metres_per_pixel
        return np.stack([p[..., 0] * s, (self.height_px - 1 - p[..., 1]) * s], axis=-1)

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """World [x, y] (..., 2) -> fractional [col, row] (..., 2)."""
        q = np.asarray(xy, dtype=float)
        s = self.metres_per_pixel
        return np.stack([q[..., 0] / s, self.height_px - 1 - q[..., 1] / s], axis=-1)

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        """World position of the centre of pixel (col 0, row 0)."""
        return 0.0, (self.height_px - 1) * self.metres_per_pixel

    def georeference(self) -> dict[str, Any] | None:
        """The lat/lon georeference of the map (two_points preferred, else anchor), or None."""
        if self.two_points:
            a, b = self.two_points
            return georef_mod.two_points_georeference(
                tuple(self.pixel_to_world(a.px)), (a.lat_deg, a.lon_deg),
                tuple(self.pixel_to_world(b.px)), (b.lat_deg, b.lon_deg))
        if self.anchor:
            return georef_mod.anchor_georeference(tuple(self.pixel_to_world(self.anchor.px)),
                                                  self.anchor.lat_deg, self.anchor.lon_deg)
        return None

    def polygons(self, kind: str) -> list[DrawnPolygon]:
        if kind not in POLYGON_CLASSES:
            raise KeyError(f"unknown polygon class {kind!r} (allowed: {', '.join(POLYGON_CLASSES)})")
        return getattr(self, kind)

    # -- files -----------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        scale: dict[str, Any] = {}
        if self.scale_given:
            scale["metres_per_pixel"] = self.metres_per_pixel
        if self.two_points:
            scale["two_points"] = [{"px": [_num(p.px[0]), _num(p.px[1])], "lat_deg": p.lat_deg,
                                    "lon_deg": p.lon_deg} for p in self.two_points]
        d: dict[str, Any] = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "description": self.description,
            "pixel_convention": "[col, row], 0-based, integer = pixel centre, row 0 at the top; "
                                "world x = col*s, y = (height-1-row)*s",
            "image": self.image,
            "size_px": {"width": self.width_px, "height": self.height_px},
            "scale": scale,
        }
        if self.anchor:
            d["anchor"] = {"px": [_num(self.anchor.px[0]), _num(self.anchor.px[1])],
                           "lat_deg": self.anchor.lat_deg, "lon_deg": self.anchor.lon_deg}
        if self.junctions:
            d["junctions"] = self.junctions
        for kind in POLYGON_CLASSES:
            d[kind] = [p.to_json() for p in self.polygons(kind)]
        return d

    def save(self, folder: str | Path) -> Path:
        """Write ``drawing.json`` into ``folder`` (the image is written separately)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / DRAWING_JSON
        path.write_text(json.dumps(self.to_json(), indent=1) + "\n")
        return path


# --------------------------------------------------------------------------- parsing
def _parse_point(v: Any, where: str) -> tuple[float, float]:
    if (not isinstance(v, (list, tuple)) or len(v) != 2
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v)):
        raise DrawingError(f"{where}: expected a pixel point [col, row] of two finite numbers, got {v!r}")
    return float(v[0]), float(v[1])


def _parse_two_point(v: Any, where: str) -> TwoPoint:
    if not isinstance(v, dict):
        raise DrawingError(f"{where}: expected {{px: [col, row], lat_deg, lon_deg}}, got {v!r}")
    missing = {"px", "lat_deg", "lon_deg"} - set(v)
    if missing:
        raise DrawingError(f"{where}: missing {', '.join(sorted(missing))}")
    lat, lon = v["lat_deg"], v["lon_deg"]
    if not isinstance(lat, (int, float)) or not -90 < lat < 90:
        raise DrawingError(f"{where}.lat_deg: must be a number in (-90, 90), got {lat!r}")
    if not isinstance(lon, (int, float)) or not -180 <= lon <= 180:
        raise DrawingError(f"{where}.lon_deg: must be a number in [-180, 180], got {lon!r}")
    return TwoPoint(px=_parse_point(v["px"], f"{where}.px"), lat_deg=float(lat), lon_deg=float(lon))


def _parse_polygon(kind: str, i: int, v: Any, where: str, seen_ids: dict[str, str]) -> DrawnPolygon:
    here = f"{where}: {kind}[{i}]"
    if not isinstance(v, dict):
        raise DrawingError(f"{here}: expected an object {{id, polygon}}, got {type(v).__name__}")
    pid = v.get("id", v.get("name"))
    if not isinstance(pid, str) or not pid:
        raise DrawingError(f"{here}: needs an 'id' (a non-empty string naming the polygon)")
    here = f"{where}: {kind}[{i}] {pid!r}"
    if pid in seen_ids:
        raise DrawingError(f"{here}: id already used by {seen_ids[pid]}; ids must be unique in the file")
    seen_ids[pid] = f"{kind}[{i}]"
    raw = v.get("polygon")
    if not isinstance(raw, list) or len(raw) < 3:
        raise DrawingError(f"{here}: 'polygon' must be a list of at least 3 [col, row] points")
    pts = np.array([_parse_point(p, f"{here}.polygon[{j}]") for j, p in enumerate(raw)], dtype=float)
    limit = None
    if kind == "speed_limits":
        limit = v.get("limit_kmh")
        if not isinstance(limit, (int, float)) or isinstance(limit, bool) or not limit > 0:
            raise DrawingError(f"{here}: a speed-limit zone needs 'limit_kmh' > 0, got {limit!r}")
        limit = float(limit)
    elif "limit_kmh" in v:
        raise DrawingError(f"{here}: 'limit_kmh' only belongs to speed_limits")
    holes = []
    if "holes" in v:
        if kind != "roads":
            raise DrawingError(f"{here}: 'holes' only belong to roads (draw marks as plain polygons)")
        if not isinstance(v["holes"], list):
            raise DrawingError(f"{here}: 'holes' must be a list of polygons")
        for k, h in enumerate(v["holes"]):
            if not isinstance(h, list) or len(h) < 3:
                raise DrawingError(f"{here}: holes[{k}] must be a list of at least 3 [col, row] points")
            holes.append(np.array([_parse_point(q, f"{here}.holes[{k}][{j}]") for j, q in enumerate(h)], dtype=float))
    extra = {k: val for k, val in v.items() if k not in ("id", "polygon", "limit_kmh", "holes")}
    return DrawnPolygon(kind=kind, id=pid, points_px=pts, limit_kmh=limit, extra=extra, holes_px=holes)


def drawing_from_dict(data: dict[str, Any], where: str = "<drawing>", folder: Path | None = None) -> Drawing:
    """Validate an annotation dict into a :class:`Drawing`; errors name ``where`` and the entry."""
    if not isinstance(data, dict):
        raise DrawingError(f"{where}: the annotation must be a JSON object")
    if data.get("format", FORMAT_NAME) != FORMAT_NAME:
        raise DrawingError(f"{where}: format is {data.get('format')!r}, expected {FORMAT_NAME!r}")
    if data.get("format_version", FORMAT_VERSION) != FORMAT_VERSION:
        raise DrawingError(f"{where}: format_version {data.get('format_version')!r} is not supported "
                           f"(this version reads {FORMAT_VERSION})")
    unknown = set(data) - _TOP_LEVEL_KEYS
    if unknown:
        raise DrawingError(f"{where}: unknown field(s) {', '.join(sorted(unknown))} "
                           f"(allowed: {', '.join(sorted(_TOP_LEVEL_KEYS))})")
    size = data.get("size_px")
    if (not isinstance(size, dict) or not all(isinstance(size.get(k), int) and size[k] > 0
                                              for k in ("width", "height"))):
        raise DrawingError(f"{where}: size_px must be {{width: int > 0, height: int > 0}}, got {size!r}")
    w, h = size["width"], size["height"]

    scale = data.get("scale")
    if not isinstance(scale, dict) or not ({"metres_per_pixel", "two_points"} & set(scale)):
        raise DrawingError(f"{where}: scale must give metres_per_pixel and/or two_points, got {scale!r}")
    extra_scale = set(scale) - {"metres_per_pixel", "two_points"}
    if extra_scale:
        raise DrawingError(f"{where}: scale: unknown field(s) {', '.join(sorted(extra_scale))}")
    two_points = None
    if "two_points" in scale:
        tp = scale["two_points"]
        if not isinstance(tp, list) or len(tp) != 2:
            raise DrawingError(f"{where}: scale.two_points must list exactly two reference points")
        two_points = [_parse_two_point(p, f"{where}: scale.two_points[{i}]") for i, p in enumerate(tp)]
        try:
            s_tp = georef_mod.scale_from_two_points(two_points[0].px, two_points[1].px,
                                                    (two_points[0].lat_deg, two_points[0].lon_deg),
                                                    (two_points[1].lat_deg, two_points[1].lon_deg))
        except georef_mod.GeoreferenceError as e:
            raise DrawingError(f"{where}: scale.two_points: {e}") from None
        if not s_tp > 0:
            raise DrawingError(f"{where}: scale.two_points: the two points have the same lat/lon")
    if "metres_per_pixel" in scale:
        s = scale["metres_per_pixel"]
        if not isinstance(s, (int, float)) or isinstance(s, bool) or not (s > 0 and math.isfinite(s)):
            raise DrawingError(f"{where}: scale.metres_per_pixel must be a number > 0, got {s!r}")
        s = float(s)
        if two_points is not None and abs(s_tp - s) > SCALE_AGREEMENT_REL * s:
            raise DrawingError(
                f"{where}: scale.metres_per_pixel {s} and the two_points scale {s_tp:.6g} m/px disagree by more "
                f"than {SCALE_AGREEMENT_REL:.0%}: fix the reference points or drop one of the two")
        scale_given = True
    else:
        s, scale_given = s_tp, False

    anchor = _parse_two_point(data["anchor"], f"{where}: anchor") if "anchor" in data else None
    seen: dict[str, str] = {}
    polys = {}
    for kind in POLYGON_CLASSES:
        raw = data.get(kind, [])
        if not isinstance(raw, list):
            raise DrawingError(f"{where}: {kind} must be a list of polygons")
        polys[kind] = [_parse_polygon(kind, i, v, where, seen) for i, v in enumerate(raw)]
    if not polys["roads"]:
        raise DrawingError(f"{where}: roads is empty: a map needs at least one road polygon")
    junctions = data.get("junctions", [])
    if not isinstance(junctions, list):
        raise DrawingError(f"{where}: junctions must be a list of {{id, px}}")
    for i, j in enumerate(junctions):
        if not isinstance(j, dict) or not isinstance(j.get("id"), str):
            raise DrawingError(f"{where}: junctions[{i}] needs an 'id' and a 'px'")
        _parse_point(j.get("px"), f"{where}: junctions[{i}].px")
    image = data.get("image")
    if image is not None and not isinstance(image, str):
        raise DrawingError(f"{where}: image must be a file name relative to the annotation, got {image!r}")
    return Drawing(name=str(data.get("name") or (folder.name if folder else "drawing")), width_px=w, height_px=h,
                   metres_per_pixel=s, two_points=two_points, scale_given=scale_given, anchor=anchor,
                   junctions=junctions, image=image, description=str(data.get("description", "")),
                   folder=folder, **polys)


def load_drawing(path: str | Path) -> Drawing:
    """Read ``drawing.json`` (a folder holding it, or the file itself) and check it against its image."""
    p = Path(path)
    if p.is_dir():
        p = p / DRAWING_JSON
    if not p.is_file():
        raise DrawingError(f"{p}: no annotation file; a drawn map folder needs {DRAWING_JSON} "
                           "(see cosim/world/drawn.py for the format)")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise DrawingError(f"{p}: not valid JSON ({e})") from None
    d = drawing_from_dict(data, where=str(p), folder=p.parent)
    if d.image:
        img_path = p.parent / d.image
        if not img_path.is_file():
            raise DrawingError(f"{p}: image {d.image!r} not found next to the annotation ({img_path})")
        img = cv2.imread(str(img_path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise DrawingError(f"{img_path}: not a readable image")
        if img.shape[:2] != (d.height_px, d.width_px):
            raise DrawingError(f"{p}: size_px {d.width_px}x{d.height_px} does not match image {d.image!r} "
                               f"({img.shape[1]}x{img.shape[0]}); polygons are in the image's pixels")
    return d


# --------------------------------------------------------------------------- rasterising
def rasterise_drawing(drawing: Drawing, where: str | None = None) -> OccupancyGrid:
    """Occupancy grid of a drawing: road union, marks over road cells, zones and zone index."""
    where = where or (str(drawing.folder / DRAWING_JSON) if drawing.folder else drawing.name)
    shape = (drawing.height_px, drawing.width_px)
    codes = np.zeros(shape, dtype=np.uint8)
    for poly in drawing.roads:
        m = poly.mask(shape)
        if not m.any():
            raise DrawingError(f"{where}: road {poly.id!r} covers no pixel of the "
                               f"{drawing.width_px}x{drawing.height_px} image (is it inside the image, with an area?)")
        codes[m] = Code.ROAD
    road = codes != Code.OFF_ROAD
    zone_index = np.zeros(shape, dtype=np.uint16)
    zones: list[Zone] = []
    for kind, code in MARK_CLASSES:
        for poly in drawing.polygons(kind):
            m = polygon_mask(poly.points_px, shape)
            on_road = m & road
            if not on_road.any():
                where_px = np.round(poly.points_px.mean(axis=0), 1).tolist()
                raise DrawingError(
                    f"{where}: {kind} polygon {poly.id!r} (around pixel [col, row] {where_px}) lies outside "
                    "every road: marks must lie on a road polygon; move it or draw the road under it")
            index = len(zones) + 1
            codes[on_road] = code
            zone_index[on_road] = index
            zones.append(Zone(index=index, code=int(code), name=poly.id,
                              polygon_xy_m=tuple(map(tuple, drawing.pixel_to_world(poly.points_px).tolist())),
                              speed_limit_kmh=poly.limit_kmh))
    return OccupancyGrid(codes=codes, resolution_m=drawing.metres_per_pixel, origin_xy_m=drawing.origin_xy_m,
                         name=drawing.name, zones=zones, zone_index=zone_index,
                         georeference=drawing.georeference(),
                         source={"kind": "drawing", "annotation": DRAWING_JSON, "image": drawing.image,
                                 "format_version": FORMAT_VERSION})


def build_drawn_map(folder: str | Path, out_dir: str | Path | None = None) -> OccupancyGrid:
    """Load ``folder/drawing.json``, rasterise it and save the grid into ``out_dir`` (default: ``folder``)."""
    drawing = load_drawing(folder)
    grid = rasterise_drawing(drawing)
    grid.save(out_dir if out_dir is not None else folder)
    return grid


# --------------------------------------------------------------------------- the image
#: Colours (RGB) of the rendered drawing: a plan, not the occupancy colours.
IMAGE_COLOURS_RGB: dict[str, tuple[int, int, int]] = {
    "background": (214, 222, 196),
    "buildings": (176, 150, 128),
    "tall_buildings": (120, 96, 84),
    "roads": (92, 92, 96),
    "crosswalks": (245, 245, 245),
    "traffic_lights": (40, 90, 230),
    "stop_signs": (220, 40, 40),
    "speed_limits": (40, 200, 210),
    "gps_breakups": (250, 160, 30),
}
_SUBPIXEL_SHIFT = 4


def _cv_points(points_px: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(points_px, dtype=float) * (1 << _SUBPIXEL_SHIFT)).astype(np.int32)


def render_drawing_image(drawing: Drawing) -> np.ndarray:
    """An RGB (H, W, 3) picture of the annotation: what a user's drawn map.png would look like.

    Buildings are filled (tall ones, ``height_m`` >= 30, darker), roads dark grey, marks in
    their colours; breakup zones are outlined so the road under them stays visible.
    """
    img = np.empty((drawing.height_px, drawing.width_px, 3), dtype=np.uint8)
    img[:] = IMAGE_COLOURS_RGB["background"]

    def fill(polys: list[DrawnPolygon], colour: tuple[int, int, int]) -> None:
        for p in polys:  # one call each: a multi-polygon call would leave overlaps unfilled (even-odd)
            cv2.fillPoly(img, [_cv_points(p.points_px)], colour, lineType=cv2.LINE_AA, shift=_SUBPIXEL_SHIFT)

    tall = [b for b in drawing.buildings if float(b.extra.get("height_m", 0)) >= 30]
    low = [b for b in drawing.buildings if b not in tall]
    fill(low, IMAGE_COLOURS_RGB["buildings"])
    fill(tall, IMAGE_COLOURS_RGB["tall_buildings"])
    fill([r for r in drawing.roads if not r.holes_px], IMAGE_COLOURS_RGB["roads"])
    for r in drawing.roads:  # roads with holes: their exact pixels (never paint over the island)
        if r.holes_px:
            img[r.mask(img.shape[:2])] = IMAGE_COLOURS_RGB["roads"]
    for kind, _ in MARK_CLASSES[:-1]:
        fill(drawing.polygons(kind), IMAGE_COLOURS_RGB[kind])
    if drawing.gps_breakups:
        cv2.polylines(img, [_cv_points(p.points_px) for p in drawing.gps_breakups], True,
                      IMAGE_COLOURS_RGB["gps_breakups"], thickness=3, lineType=cv2.LINE_AA, shift=_SUBPIXEL_SHIFT)
    return img


def write_drawing_image(drawing: Drawing, folder: str | Path, file_name: str = "map.png") -> Path:
    """Render the annotation to ``folder/file_name`` (PNG) and record it as the drawing's image."""
    path = Path(folder) / file_name
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(render_drawing_image(drawing), cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
    drawing.image = file_name
    return path
