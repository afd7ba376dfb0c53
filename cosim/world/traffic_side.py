"""Which side of the road a map drives on: a flag, else the map's location in a table of left-hand countries.

SUMO builds a left-hand net with netconvert's ``--lefthand`` (lanes left of the centre line,
junctions and crossings mirrored, turnarounds on the right), and marks it ``lefthand="true"``
on the net's root element. An import asks for it with ``--lefthand`` (``--righthand`` for the
other side); with neither, it is chosen from the map's location: left-hand when the map's
bounding box (lon/lat) lies inside one of the boxes of ``data/lefthand_countries.json``
(Natural Earth's country subunits; coarse: see the table's own notes).
"""

from __future__ import annotations

import gzip
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from cosim.errors import CosimError
from cosim.world.georef import world_to_latlon

#: the table of left-hand-traffic countries' bounding boxes (see its "source" and "coarse" notes)
LEFTHAND_TABLE = Path(__file__).resolve().parent / "data" / "lefthand_countries.json"

#: (west, south, east, north) in degrees
LonLatBox = tuple[float, float, float, float]


@dataclass(frozen=True)
class TrafficSide:
    """The side an import builds its net for, and why (for the import's report and record)."""

    lefthand: bool
    reason: str

    @property
    def name(self) -> str:
        return "left" if self.lefthand else "right"

    def to_json(self) -> dict:
        return {"lefthand": self.lefthand, "reason": self.reason}

    def report_line(self) -> str:
        """The import's line saying the side and why."""
        return f"traffic: {self.name}-hand ({self.reason})"


@lru_cache(maxsize=1)
def lefthand_boxes() -> tuple[tuple[str, str, LonLatBox], ...]:
    """(country name, subunit, box) of every left-hand-traffic box in the shipped table."""
    try:
        doc = json.loads(LEFTHAND_TABLE.read_text())
    except (OSError, ValueError) as e:
        raise CosimError(f"{LEFTHAND_TABLE}: the table of left-hand-traffic countries cannot be read ({e}); "
                         "reinstall gnc-cosim, or pass --lefthand / --righthand") from e
    return tuple((c["name"], b["subunit"], tuple(float(v) for v in b["box"]))
                 for c in doc["countries"] for b in c["boxes"])


def _inside(point: tuple[float, float], box: LonLatBox) -> bool:
    lon, lat = point
    w, s, e, n = box
    return w <= lon <= e and s <= lat <= n


def lefthand_country_of(bbox: LonLatBox) -> str | None:
    """The left-hand-traffic country whose boxes hold all four corners of ``bbox`` (west, south, east, north), or None.

    Boxes overlap (Johannesburg lies in Botswana's box too): of several, the one whose box centre is
    nearest the map's centre is named. Either way the side is the same.
    """
    w, s, e, n = bbox
    corners = ((w, s), (w, n), (e, s), (e, n))
    centre = (0.5 * (w + e), 0.5 * (s + n))
    by_country: dict[str, list[LonLatBox]] = {}
    for country, _, box in lefthand_boxes():
        by_country.setdefault(country, []).append(box)
    best: tuple[float, str] | None = None
    for country, boxes in by_country.items():
        if all(any(_inside(c, b) for b in boxes) for c in corners):
            near = min((math.dist(((b[0] + b[2]) / 2, (b[1] + b[3]) / 2), centre) for b in boxes
                        if _inside(centre, b)), default=math.inf)
            if best is None or near < best[0]:
                best = (near, country)
    return None if best is None else best[1]


def georeferenced_box(georeference: dict | None, bounds_xy_m: tuple[float, float, float, float]) -> LonLatBox | None:
    """(west, south, east, north) of a map's world box through its georeference (a drawing's two points or
    anchor, a net's projection); None for a map with no georeference (no location)."""
    if not georeference:
        return None
    x0, y0, x1, y1 = bounds_xy_m
    latlon = world_to_latlon(georeference, np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]], float))
    lat, lon = latlon[:, 0], latlon[:, 1]
    return float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max())


def choose_traffic_side(requested: bool | None, bbox: LonLatBox | None) -> TrafficSide:
    """``requested`` (True left, False right) wins; else left-hand when ``bbox`` lies in a left-hand country."""
    if requested is not None:
        return TrafficSide(bool(requested), f"{'--lefthand' if requested else '--righthand'} given")
    if bbox is None:
        return TrafficSide(False, "the map has no location (no lon/lat bounds): right-hand, the default; "
                                  "pass --lefthand for a left-hand map")
    country = lefthand_country_of(bbox)
    box = ", ".join(f"{v:.4f}" for v in bbox)
    if country is not None:
        return TrafficSide(True, f"the map's bounding box ({box}) lies in {country}, which drives on the left "
                                 "(--righthand overrides)")
    return TrafficSide(False, f"the map's bounding box ({box}) lies in no left-hand-traffic country "
                              "(--lefthand overrides)")


def net_is_lefthand(net_file: str | Path) -> bool:
    """Does this SUMO net drive on the left (``lefthand="true"`` on its root element)?"""
    opener = gzip.open if str(net_file).endswith(".gz") else open
    try:
        with opener(net_file, "rb") as f:
            for _, elem in ET.iterparse(f, events=("start",)):
                return elem.get("lefthand", "false").lower() in ("true", "1", "yes", "on", "x")
    except (ET.ParseError, OSError, EOFError) as e:
        raise CosimError(f"{net_file}: not a readable SUMO net ({e})") from e
    return False
