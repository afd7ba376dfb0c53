"""The map editor's server side: list and open maps, check marks against the roads, save a drawing and import it.

Saving calls :func:`cosim.world.drawing_import.import_drawing` (what ``cosim import drawing`` runs) on the
map's own folder, so the studio writes exactly the files the command reads and writes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError
from cosim.studio.confine import DataRoots, PathRefused, check_name
from cosim.world.codes import Code
from cosim.world.drawn import DRAWING_JSON, MARK_CLASSES, POLYGON_CLASSES, drawing_from_dict
from cosim.world.grid import OccupancyGrid

#: image types the editor accepts for a new map, by their first bytes
IMAGE_MAGIC = {b"\x89PNG\r\n\x1a\n": ".png", b"\xff\xd8\xff": ".jpg"}
#: lane centre lines go to the browser with points at least this far apart (m)
LANE_POINT_STEP_M = 1.0


def list_maps(roots: DataRoots) -> list[dict[str, Any]]:
    """Every map folder under maps/ (and the extra folders): name, path, whether it has a grid, drawing, net."""
    out = []
    for key, base in roots.folders.items():
        if key != "maps" and not key.startswith("extra/"):
            continue
        if not base.is_dir():
            continue
        for d in sorted(p for p in base.iterdir() if p.is_dir()):
            grid, drawing = (d / "grid.json").is_file(), (d / DRAWING_JSON).is_file()
            if grid or drawing:
                out.append({"name": d.name, "path": roots.relative(d), "grid": grid, "drawing": drawing,
                            "net": net_file_of(roots, d) is not None})
    return out


def net_file_of(roots: DataRoots, map_dir: Path) -> Path | None:
    """The SUMO net of a map folder: sumo_nets/NAME/NAME.net.xml beside its maps/ (as the scenario resolves it)."""
    name = map_dir.name
    for base in (map_dir.parent.parent / "sumo_nets", roots.folder("sumo_nets")):
        for c in (base / name / f"{name}.net.xml", base / name / f"{name}.net.xml.gz"):
            if c.is_file():
                return c
    return None


def map_info(roots: DataRoots, rel: str) -> dict[str, Any]:
    """What the editor shows of a map: its image, size, pixel -> world transform, drawing, zones, net."""
    d = roots.resolve(rel)
    if not d.is_dir():
        raise PathRefused(f"map {rel!r}: no such folder")
    info: dict[str, Any] = {"name": d.name, "path": roots.relative(d), "drawing": None, "zones": []}
    if (d / DRAWING_JSON).is_file():
        info["drawing"] = json.loads((d / DRAWING_JSON).read_text())
    if (d / "grid.json").is_file():
        g = json.loads((d / "grid.json").read_text())
        info["grid"] = {"resolution_m": g["resolution_m"], "origin_xy_m": g["origin_xy_m"],
                        "width": g["size_px"]["width"], "height": g["size_px"]["height"],
                        "georeference": g.get("georeference")}
        info["zones"] = [{"index": z["index"], "code": z["code"], "name": z["name"],
                          "polygon_xy_m": z.get("polygon_xy_m"), "limit_kmh": z.get("limit_kmh")}
                         for z in g.get("zones", [])]
    drawing = info["drawing"]
    if drawing and drawing.get("image") and (d / drawing["image"]).is_file():
        info["image"] = roots.relative(d / drawing["image"])
    elif (d / "grid.png").is_file():
        info["image"] = roots.relative(d / "grid.png")
    net = net_file_of(roots, d)
    info["net"] = roots.relative(net) if net is not None else None
    return info


def lane_lines(roots: DataRoots, rel_map: str) -> list[dict[str, Any]]:
    """The net's car lanes (not the junctions' internal ones) as world polylines, for drawing over the map."""
    from cosim.world.lane_network import load_lane_network

    d = roots.resolve(rel_map)
    net = net_file_of(roots, d)
    if net is None:
        return []
    lanes = load_lane_network(net)
    out = []
    for k, lane_id in enumerate(lanes.lane_ids):
        if lanes.lane_internal[k]:
            continue
        shp = np.asarray(lanes.shape(k), float)
        keep = [0]
        for i in range(1, len(shp) - 1):
            if np.hypot(*(shp[i] - shp[keep[-1]])) >= LANE_POINT_STEP_M:
                keep.append(i)
        keep.append(len(shp) - 1)
        out.append({"id": lane_id, "width_m": float(lanes.lane_width_m[k]),
                    "speed_mps": float(lanes.lane_speed_mps[k]), "xy": np.round(shp[keep], 2).tolist()})
    return out


def store_image(roots: DataRoots, name: str, data: bytes) -> dict[str, Any]:
    """A new map's image into maps/NAME/map.png (or .jpg); its size in pixels. The folder must not be a map yet."""
    import cv2

    check_name(name, "map name")
    ext = next((e for m, e in IMAGE_MAGIC.items() if data.startswith(m)), None)
    if ext is None:
        raise CosimError("the image is neither PNG nor JPEG: save it as PNG and open it again")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise CosimError("the image could not be decoded: save it as PNG and open it again")
    d = roots.folder("maps") / name
    if (d / "grid.json").exists() or (d / DRAWING_JSON).exists():
        raise CosimError(f"map {name!r} exists already: choose another name (or open it from the list)")
    d.mkdir(parents=True, exist_ok=True)
    for e in IMAGE_MAGIC.values():  # one image per map folder
        (d / f"map{e}").unlink(missing_ok=True)
    (d / f"map{ext}").write_bytes(data)
    return {"image": roots.relative(d / f"map{ext}"), "width": int(img.shape[1]), "height": int(img.shape[0]),
            "path": roots.relative(d)}


def mark_road_overlap(drawing: dict[str, Any]) -> dict[str, bool]:
    """For each mark polygon (by id): does it cover a road pixel? (the drawing format's own rule: a mark that
    covers no road pixel is an error). Uses the format's own reading and masks."""
    dr = drawing_from_dict({**drawing, **{k: drawing.get(k, []) for k in POLYGON_CLASSES}}, where="drawing")
    shape = (dr.height_px, dr.width_px)
    road = np.zeros(shape, bool)
    for p in dr.roads:
        road |= p.mask(shape)
    out = {}
    for cls, _ in MARK_CLASSES:
        for p in dr.polygons(cls):
            out[p.id] = bool((p.mask(shape) & road).any())
    return out


def save_drawing(roots: DataRoots, rel_map: str, drawing: dict[str, Any]) -> dict[str, Any]:
    """Write drawing.json into the map folder and run ``cosim import drawing`` on it in place; its report lines.

    The drawing is read with the format's own parser first, so a malformed one is refused before anything is
    written (the parser's message names the entry).
    """
    from cosim.world.drawing_import import import_drawing

    d = roots.resolve(rel_map)
    name = check_name(d.name, "map name")
    if d.parent != roots.folder("maps") and not any(d.parent == p for k, p in roots.folders.items()
                                                    if k.startswith("extra/")):
        raise PathRefused(f"map {rel_map!r}: a drawn map lives directly in maps/ (maps/NAME)")
    dr = drawing_from_dict(drawing, where=f"{rel_map}/{DRAWING_JSON}", folder=d)
    dr.name = name
    out_root = d.parent.parent
    dr.save(d)
    result = import_drawing(d, name, out_root=out_root)
    grid: OccupancyGrid = result.grid
    return {"lines": result.report_lines(), "lint": result.lint.to_json(),
            "lane_coverage": result.lane_coverage, "net": roots.relative(result.net_file),
            "zones": len(grid.zones), "road_cells": int((grid.codes != Code.OFF_ROAD).sum())}
