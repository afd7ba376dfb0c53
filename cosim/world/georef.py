"""Georeference: world metres <-> latitude/longitude, and GeoJSON export of a path.

Three kinds, stored as plain dicts in ``OccupancyGrid.georeference`` (and grid.json):

- ``{"kind": "two_points", "points": [{"xy_m": [x, y], "lat_deg": .., "lon_deg": ..}, x2]}``:
  the seed's rule (seed-algorithms G1): latitude is linear in world y and
  longitude linear in world x, through the two reference points (north-up map).
- ``{"kind": "anchor", "xy_m": [x, y], "lat_deg": .., "lon_deg": ..}``: one point,
  local tangent plane (north = +y, metres per degree from a spherical earth).
- ``{"kind": "sumo_proj", "proj_parameter": .., "net_offset_m": [ox, oy], ...}``: a SUMO
  net's own projection (OSM imports), exact through pyproj as SUMO projects.

Earth radius 6 371 000 m, as the seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError, MissingPartError

EARTH_RADIUS_M = 6_371_000.0


class GeoreferenceError(CosimError):
    """A georeference is missing or malformed."""


def haversine_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Great-circle distance in metres on the seed's sphere."""
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dp, dl = p2 - p1, math.radians(lon2_deg - lon1_deg)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(a))


def scale_from_two_points(px1: tuple[float, float], px2: tuple[float, float],
                          latlon1_deg: tuple[float, float], latlon2_deg: tuple[float, float]) -> float:
    """Metres per pixel = haversine distance / pixel distance (the seed's real-map scale)."""
    d_px = math.hypot(px2[0] - px1[0], px2[1] - px1[1])
    if d_px == 0:
        raise GeoreferenceError("the two reference pixels are the same point: pick two distinct pixels")
    return haversine_m(latlon1_deg[0], latlon1_deg[1], latlon2_deg[0], latlon2_deg[1]) / d_px


def two_points_georeference(xy1_m: tuple[float, float], latlon1_deg: tuple[float, float],
                            xy2_m: tuple[float, float], latlon2_deg: tuple[float, float]) -> dict[str, Any]:
    ref = {"kind": "two_points", "points": [
        {"xy_m": [float(xy1_m[0]), float(xy1_m[1])], "lat_deg": float(latlon1_deg[0]), "lon_deg": float(latlon1_deg[1])},
        {"xy_m": [float(xy2_m[0]), float(xy2_m[1])], "lat_deg": float(latlon2_deg[0]), "lon_deg": float(latlon2_deg[1])},
    ]}
    _linear_coefficients(ref)  # validates
    return ref


def anchor_georeference(xy_m: tuple[float, float], lat_deg: float, lon_deg: float) -> dict[str, Any]:
    if not -90 < lat_deg < 90:
        raise GeoreferenceError(f"anchor latitude {lat_deg} deg is outside (-90, 90)")
    return {"kind": "anchor", "xy_m": [float(xy_m[0]), float(xy_m[1])], "lat_deg": float(lat_deg),
            "lon_deg": float(lon_deg)}


def _linear_coefficients(georef: dict[str, Any]) -> tuple[float, float, float, float]:
    """(lat0, dlat/dy, lon0, dlon/dx) with lat = lat0 + y*dlat_dy, lon = lon0 + x*dlon_dx."""
    if not isinstance(georef, dict) or "kind" not in georef:
        raise GeoreferenceError(f"georeference must be a dict with a 'kind', got {georef!r}")
    kind = georef["kind"]
    if kind == "two_points":
        try:
            (p1, p2) = georef["points"]
            x1, y1 = p1["xy_m"]
            x2, y2 = p2["xy_m"]
            la1, lo1, la2, lo2 = p1["lat_deg"], p1["lon_deg"], p2["lat_deg"], p2["lon_deg"]
        except (KeyError, ValueError, TypeError) as e:
            raise GeoreferenceError(f"two_points georeference needs two points with xy_m, lat_deg, lon_deg ({e})") from None
        if y1 == y2 or x1 == x2:
            raise GeoreferenceError(
                "two_points georeference: the reference points must differ in both x and y "
                "(latitude follows y, longitude follows x); pick points on a diagonal")
        dlat_dy = (la2 - la1) / (y2 - y1)
        dlon_dx = (lo2 - lo1) / (x2 - x1)
        return la1 - y1 * dlat_dy, dlat_dy, lo1 - x1 * dlon_dx, dlon_dx
    if kind == "anchor":
        try:
            x0, y0 = georef["xy_m"]
            la0, lo0 = georef["lat_deg"], georef["lon_deg"]
        except (KeyError, ValueError, TypeError) as e:
            raise GeoreferenceError(f"anchor georeference needs xy_m, lat_deg, lon_deg ({e})") from None
        dlat_dy = math.degrees(1.0 / EARTH_RADIUS_M)
        dlon_dx = math.degrees(1.0 / (EARTH_RADIUS_M * math.cos(math.radians(la0))))
        return la0 - y0 * dlat_dy, dlat_dy, lo0 - x0 * dlon_dx, dlon_dx
    raise GeoreferenceError(f"unknown georeference kind {kind!r} (allowed: two_points, anchor, sumo_proj)")


def _proj(georef: dict[str, Any]):
    if georef.get("kind") != "sumo_proj":
        raise GeoreferenceError(f"georeference kind {georef.get('kind')!r} is not 'sumo_proj'")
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


def sumo_proj_world_to_latlon(georef: dict[str, Any], xy_m: np.ndarray) -> np.ndarray:
    """World (net) metres (..., 2) -> [lat_deg, lon_deg] (..., 2): the order of cosim.world.georef."""
    return sumo_proj_xy_to_lonlat(georef, xy_m)[..., ::-1]


def sumo_proj_latlon_to_world(georef: dict[str, Any], latlon_deg: np.ndarray) -> np.ndarray:
    """[lat_deg, lon_deg] (..., 2) -> world (net) metres (..., 2)."""
    return sumo_proj_lonlat_to_xy(georef, np.asarray(latlon_deg, float)[..., ::-1])


def world_to_latlon(georef: dict[str, Any], xy_m: np.ndarray) -> np.ndarray:
    """World points (..., 2) [x, y] -> (..., 2) [lat_deg, lon_deg]."""
    if isinstance(georef, dict) and georef.get("kind") == "sumo_proj":
        return sumo_proj_world_to_latlon(georef, xy_m)
    lat0, dlat_dy, lon0, dlon_dx = _linear_coefficients(georef)
    xy = np.asarray(xy_m, dtype=float)
    return np.stack([lat0 + xy[..., 1] * dlat_dy, lon0 + xy[..., 0] * dlon_dx], axis=-1)


def latlon_to_world(georef: dict[str, Any], latlon_deg: np.ndarray) -> np.ndarray:
    """(..., 2) [lat_deg, lon_deg] -> world points (..., 2) [x, y]."""
    if isinstance(georef, dict) and georef.get("kind") == "sumo_proj":
        return sumo_proj_latlon_to_world(georef, latlon_deg)
    lat0, dlat_dy, lon0, dlon_dx = _linear_coefficients(georef)
    ll = np.asarray(latlon_deg, dtype=float)
    return np.stack([(ll[..., 1] - lon0) / dlon_dx, (ll[..., 0] - lat0) / dlat_dy], axis=-1)


def path_to_geojson(grid: Any, xy_m: np.ndarray, properties: dict[str, Any] | None = None) -> dict[str, Any]:
    """A GeoJSON FeatureCollection with the path (N, 2) world metres as a lon/lat LineString.

    ``grid`` is an :class:`~cosim.world.grid.OccupancyGrid` (anything with ``georeference`` and ``name``).
    """
    georef = getattr(grid, "georeference", None)
    if not georef:
        raise GeoreferenceError(
            f"map {getattr(grid, 'name', '?')!r} has no georeference, so a path cannot be exported as "
            "lat/lon: give its drawing a two_points scale or an anchor, or import a georeferenced map")
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        raise GeoreferenceError("a path needs at least two points for a GeoJSON LineString")
    ll = world_to_latlon(georef, xy)
    props = {"map": getattr(grid, "name", ""), "n_points": int(len(xy))}
    props.update(properties or {})
    return {
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [[float(lo), float(la)] for la, lo in ll]},
            "properties": props,
        }],
    }


def write_geojson(path: str | Path, geojson: dict[str, Any]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(geojson, indent=1))
    return p
