"""Import a seed simulator map folder (MAT files) into our grid, zones, route and scenario.

The seed folder holds (see ../shared/reference/seed-maps.md): ``occupancy_matrix.mat``,
``map_information.mat`` (``meters_from_MAP``), the mark polygons (``roads``,
``cross_walks``, ``traffic_lights``, ``stop_signs``, ``speed_limits``, optional
``IST_BreakUps``), ``path_points.mat`` and ``path_orientation.mat``; optionally
``meta.json`` (the open conversion, which carries the lat/lon georeference and
the safety distances the stored route was made with).

Frames: seed pixels are ``[col, row]``, 1-based. Our world frame is the seed's
``m_world``: ``x = (col-1)*s``, ``y = (H-row)*s``; the grid is the seed matrix cell
for cell (row 0 at the top, codes unchanged, 6 included) with resolution ``s``
and origin ``(0, (H-1)*s)``. A seed orientation alpha (degrees CCW on screen from
+col) is the heading alpha in this y-up frame.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim import paths
from cosim.errors import CosimError
from cosim.world.codes import Code
from cosim.world.drawing_import import import_drawing
from cosim.world.drawn import FORMAT_NAME, FORMAT_VERSION
from cosim.world.georef import two_points_georeference
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.import_staging import check_import_name
from cosim.world.raster import polygon_mask
from cosim.world.traffic_side import TrafficSide

#: Mark files in the seed's paint order: (file stem, variable, our class, code).
SEED_MARK_FILES: tuple[tuple[str, str, str, Code], ...] = (
    ("cross_walks", "cross_walks", "crosswalks", Code.CROSSWALK),
    ("traffic_lights", "traffic_lights", "traffic_lights", Code.TRAFFIC_LIGHT),
    ("stop_signs", "stop_signs", "stop_signs", Code.STOP_SIGN),
    ("speed_limits", "speed_limits", "speed_limits", Code.SPEED_LIMIT),
    ("IST_BreakUps", "ISTBreakupPoints", "gps_breakups", Code.GPS_BREAKUP),
)
#: The seed's defaults (seed-algorithms K): speed-zone limit, map maximum, energy, collision threshold.
SEED_SPEED_LIMIT_KMH = 10.0
SEED_MAX_SPEED_KMH = 20.0
SEED_ENERGY_J = 5e6
SEED_COLLISION_THRESHOLD_M = 0.1
SEED_SAFE_DISTANCE_M = 0.5
SEED_FORBIDDEN_DISTANCE_M = 1.0
SEED_RANDOM_BREAKUP_PROBABILITY = 0.001


class SeedImportError(CosimError):
    """A seed map folder is missing a file or holds something unexpected."""


@dataclass
class SeedMap:
    """A seed map read into our frame."""

    name: str
    grid: OccupancyGrid
    #: user checkpoints, world metres (n, 2), start first
    checkpoints_xy_m: np.ndarray
    start_heading_deg: float
    end_heading_deg: float
    #: the seed's polygons per our class, 1-based pixel [col, row] (k, 2) each
    polygons_px: dict[str, list[np.ndarray]] = field(default_factory=dict)
    #: safety distances the seed's stored route was made with
    safe_distance_m: float = SEED_SAFE_DISTANCE_M
    forbidden_distance_m: float = SEED_FORBIDDEN_DISTANCE_M
    speed_limit_kmh: float = SEED_SPEED_LIMIT_KMH
    source_folder: str = ""
    #: the side of the road its SUMO net was built for (None until one is built)
    traffic_side: TrafficSide | None = None


def _loadmat(folder: Path, stem: str, required: bool = True) -> dict[str, Any] | None:
    import scipy.io

    path = folder / f"{stem}.mat"
    if not path.is_file():
        if required:
            raise SeedImportError(f"{folder}: {path.name} not found; a seed map folder needs occupancy_matrix.mat, "
                                  "map_information.mat, path_points.mat and path_orientation.mat")
        return None
    try:
        return scipy.io.loadmat(str(path), mat_dtype=True)
    except Exception as e:  # scipy raises several types for corrupt files
        raise SeedImportError(f"{path}: not a readable MAT file ({e})") from None


def _var(d: dict[str, Any], name: str, path: str) -> Any:
    if name not in d:
        raise SeedImportError(f"{path}: variable {name!r} not found (has {', '.join(k for k in d if not k.startswith('__'))})")
    return d[name]


def _polygon_list(cell: Any) -> list[np.ndarray]:
    """A MATLAB cell array of (k, 2) polygons -> list of float arrays (empty cells give [])."""
    arr = np.asarray(cell, dtype=object)
    out = []
    for item in arr.ravel(order="F"):
        p = np.asarray(item, dtype=float)
        if p.size == 0:
            continue
        out.append(p.reshape(-1, 2))
    return out


def seed_px_to_world(px: np.ndarray, height: int, s: float) -> np.ndarray:
    """1-based seed pixels [col, row] (..., 2) -> world [x, y]: x = (col-1)*s, y = (H-row)*s."""
    p = np.asarray(px, dtype=float)
    return np.stack([(p[..., 0] - 1.0) * s, (height - p[..., 1]) * s], axis=-1)


def world_to_seed_px(xy: np.ndarray, height: int, s: float) -> np.ndarray:
    """World [x, y] (..., 2) -> 1-based seed pixels [col, row] (fractional)."""
    q = np.asarray(xy, dtype=float)
    return np.stack([q[..., 0] / s + 1.0, height - q[..., 1] / s], axis=-1)


def _georeference_from_meta(meta: dict[str, Any] | None, height: int, s: float) -> dict[str, Any] | None:
    if not meta or not meta.get("georeference"):
        return None
    refs = meta["georeference"].get("reference_points") or []
    if len(refs) != 2:
        return None
    (a, b) = refs
    return two_points_georeference(tuple(seed_px_to_world(np.array(a["px"]), height, s)), (a["lat_deg"], a["lon_deg"]),
                                   tuple(seed_px_to_world(np.array(b["px"]), height, s)), (b["lat_deg"], b["lon_deg"]))


def read_seed_map(folder: str | Path, name: str | None = None) -> SeedMap:
    """Read a seed map folder into our frame (no files written)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SeedImportError(f"{folder}: not a folder; give the seed map folder (e.g. ../shared/seed_maps/IST_campus)")
    name = name or folder.name
    occ_path = str(folder / "occupancy_matrix.mat")
    occ = np.asarray(_var(_loadmat(folder, "occupancy_matrix"), "occupancy_matrix", occ_path), dtype=float)
    if occ.ndim != 2 or not np.all(np.isfinite(occ)) or not np.all(occ == np.round(occ)) or occ.min() < 0 or occ.max() > 255:
        raise SeedImportError(f"{occ_path}: expected a 2-D matrix of integer codes 0..255")
    codes = occ.astype(np.uint8)
    height = codes.shape[0]
    info_path = str(folder / "map_information.mat")
    s = float(np.asarray(_var(_loadmat(folder, "map_information"), "meters_from_MAP", info_path)).ravel()[0])
    if not s > 0:
        raise SeedImportError(f"{info_path}: meters_from_MAP must be > 0, got {s}")

    meta = None
    if (folder / "meta.json").is_file():
        try:
            meta = json.loads((folder / "meta.json").read_text())
        except json.JSONDecodeError as e:
            raise SeedImportError(f"{folder / 'meta.json'}: not valid JSON ({e})") from None

    polygons: dict[str, list[np.ndarray]] = {}
    roads = _loadmat(folder, "roads", required=False)
    polygons["roads"] = _polygon_list(roads["roads"]) if roads and "roads" in roads else []
    speed_limit = float((meta or {}).get("speed_limit_kmh") or SEED_SPEED_LIMIT_KMH)
    zones: list[Zone] = []
    zone_index = np.zeros(codes.shape, dtype=np.uint16)
    for stem, var, kind, code in SEED_MARK_FILES:
        d = _loadmat(folder, stem, required=False)
        polys = _polygon_list(d[var]) if d is not None and var in d else []
        polygons[kind] = polys
        for i, p in enumerate(polys):
            index = len(zones) + 1
            # the cells this polygon painted: inside it (seed rule) and carrying its code in the seed matrix
            mask = polygon_mask(p - 1.0, codes.shape) & (codes == code)
            zone_index[mask] = index
            zones.append(Zone(index=index, code=int(code), name=f"{kind}_{i + 1}",
                              polygon_xy_m=tuple(map(tuple, seed_px_to_world(p, height, s).tolist())),
                              speed_limit_kmh=speed_limit if code == Code.SPEED_LIMIT else None))

    pp_path = str(folder / "path_points.mat")
    pts = _loadmat(folder, "path_points", required=False)
    if pts is None:
        pts, pp_path = _loadmat(folder, "checkpoints"), str(folder / "checkpoints.mat")
        pts_px = np.asarray(_var(pts, "checkpoints", pp_path), dtype=float)
    else:
        pts_px = np.asarray(_var(pts, "path_points", pp_path), dtype=float)
    if pts_px.ndim != 2 or pts_px.shape[1] != 2 or len(pts_px) < 2:
        raise SeedImportError(f"{pp_path}: expected at least two [col, row] checkpoints, got shape {pts_px.shape}")
    or_path = str(folder / "path_orientation.mat")
    orient = np.asarray(_var(_loadmat(folder, "path_orientation"), "path_orientation", or_path), dtype=float).ravel()
    if orient.size != 2:
        raise SeedImportError(f"{or_path}: expected [start; end] orientations in degrees, got {orient.size} values")

    safe, forbidden = SEED_SAFE_DISTANCE_M, SEED_FORBIDDEN_DISTANCE_M
    made_with = ((meta or {}).get("reference_outputs", {}).get("run_points.mat", {}) or {}).get("made_with")
    if made_with:
        safe = float(made_with.get("safe_distance_m", safe))
        forbidden = float(made_with.get("forbidden_distance_m", forbidden))

    grid = OccupancyGrid(
        codes=codes, resolution_m=s, origin_xy_m=(0.0, (height - 1) * s), name=name, zones=zones,
        zone_index=zone_index, georeference=_georeference_from_meta(meta, height, s),
        source={"kind": "seed", "folder": str(folder.resolve()),
                "frame": "x = (col-1)*s, y = (H-row)*s with the seed's 1-based [col, row]",
                "licence": "seed maps: BSD-2-Clause, (c) 2021 Joao Almeida"})
    return SeedMap(name=name, grid=grid, checkpoints_xy_m=seed_px_to_world(pts_px, height, s),
                   start_heading_deg=float(orient[0]), end_heading_deg=float(orient[1]), polygons_px=polygons,
                   safe_distance_m=safe, forbidden_distance_m=forbidden, speed_limit_kmh=speed_limit,
                   source_folder=str(folder))


def seed_scenario_dict(seed: SeedMap, map_ref: str | None = None) -> dict[str, Any]:
    """A scenario (TOML-ready dict) replaying the seed's route with the seed's settings."""
    return {
        "name": seed.name,
        "description": (f"Replays the seed simulator's stored route on its {seed.name} map "
                        "(imported with `cosim import seed`)."),
        "map": map_ref or seed.name,
        "route": {
            "checkpoints": [[float(x), float(y)] for x, y in seed.checkpoints_xy_m],
            "start_heading_deg": seed.start_heading_deg,
            "end_heading_deg": seed.end_heading_deg,
        },
        "planner": {
            "mode": "seed",
            "loss": "velocity",
            "safe_distance_m": seed.safe_distance_m,
            "forbidden_distance_m": seed.forbidden_distance_m,
        },
        "vehicle": {
            "max_speed_kmh": SEED_MAX_SPEED_KMH,
            "energy_J": SEED_ENERGY_J,
            "collision_threshold_m": SEED_COLLISION_THRESHOLD_M,
        },
        "events": {
            "speed_limit_kmh": seed.speed_limit_kmh,
            "random_breakup_probability": SEED_RANDOM_BREAKUP_PROBABILITY,
        },
        "traffic": {"vehicles_per_hour": 0.0, "persons_per_hour": 0.0},
    }


def seed_drawing_dict(seed: SeedMap) -> dict[str, Any]:
    """The seed's polygons as a drawn-map annotation (0-based pixels), for building a SUMO net.

    Degenerate polygons (fewer than 3 vertices; IST_campus has two single-vertex roads) are left
    out. Rasterising this annotation gives the seed matrix (car_track exactly; IST_campus to 5 edge
    pixels), but the imported grid is always the seed's own matrix.
    """
    g = seed.grid
    ann: dict[str, Any] = {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "name": seed.name,
        "description": f"polygons of the seed map {seed.name} (0-based pixels of its occupancy matrix)",
        "size_px": {"width": g.width, "height": g.height},
        "scale": {"metres_per_pixel": g.resolution_m},
    }
    if g.georeference and g.georeference.get("kind") == "two_points":
        pts = []
        for p in g.georeference["points"]:
            c, r = world_to_seed_px(np.array(p["xy_m"]), g.height, g.resolution_m) - 1.0
            pts.append({"px": [round(float(c), 6), round(float(r), 6)], "lat_deg": p["lat_deg"], "lon_deg": p["lon_deg"]})
        ann["scale"]["two_points"] = pts
    for kind, polys in seed.polygons_px.items():
        entries = []
        for i, p in enumerate(polys):
            if len(p) < 3:
                continue
            entry: dict[str, Any] = {"id": f"{kind}_{i + 1}"}
            if kind == "speed_limits":
                entry["limit_kmh"] = seed.speed_limit_kmh
            entry["polygon"] = [[float(c) - 1.0, float(r) - 1.0] for c, r in p]
            entries.append(entry)
        ann[kind] = entries
    return ann


def build_seed_net(seed: SeedMap, map_dir: Path, lefthand: bool | None = None) -> Any:
    """Build the SUMO net of an imported seed map from its polygons (``drawing.json`` in ``map_dir``).

    The net builder (cosim.world.drawing_import.import_drawing) writes ``<root>/sumo_nets/NAME`` and
    re-rasterises the drawing into the map folder; the seed's own matrix is then saved back over
    it, keeping only the light links (by zone name) and the net's provenance, so the grid stays
    the seed's cell for cell. ``lefthand``: the side of the road, as for a drawing (None: from the seed
    map's georeference, right-hand without one). Returns the net builder's result.
    """
    result = import_drawing(map_dir, seed.name, out_root=map_dir.parent.parent, lefthand=lefthand)
    links = {z.name: z for z in result.grid.zones if z.tls_id is not None}
    seed.grid.zones = [dataclasses.replace(z, tls_id=links[z.name].tls_id, link_index=links[z.name].link_index)
                       if z.name in links else z for z in seed.grid.zones]
    seed.grid.source.update({k: v for k, v in result.grid.source.items() if k not in seed.grid.source})
    seed.grid.save(map_dir)
    return result


def import_seed(folder: str | Path, name: str, maps_dir: str | Path, scenarios_dir: str | Path,
                overwrite: bool = True, build_net: bool = False,
                lefthand: bool | None = None) -> tuple[SeedMap, Path, Path]:
    """Write maps_dir/NAME (grid + drawing.json) and scenarios_dir/NAME.toml; returns (seed, map dir, scenario).

    ``build_net`` also builds the SUMO net into ``maps_dir/../sumo_nets/NAME`` (see :func:`build_seed_net`;
    ``lefthand`` chooses its side of the road).
    """
    import tomli_w

    check_import_name(name, SeedImportError)
    seed = read_seed_map(folder, name)
    map_dir = Path(maps_dir) / name
    scen_path = Path(scenarios_dir) / f"{name}.toml"
    if not overwrite and (map_dir.exists() or scen_path.exists()):
        raise SeedImportError(f"{map_dir} or {scen_path} already exists; choose another --name")
    seed.grid.save(map_dir)
    (map_dir / "drawing.json").write_text(json.dumps(seed_drawing_dict(seed), indent=1) + "\n")
    if build_net:
        seed.traffic_side = build_seed_net(seed, map_dir, lefthand).traffic_side
    scen_path.parent.mkdir(parents=True, exist_ok=True)
    # a map outside maps/ is referred to by its path relative to the scenario
    if map_dir.resolve().parent == paths.MAPS_DIR.resolve():
        map_ref = name
    else:
        map_ref = os.path.relpath(map_dir.resolve(), scen_path.parent.resolve())
    scen_path.write_text(f"# Imported from the seed map folder {seed.source_folder}\n"
                         + tomli_w.dumps(seed_scenario_dict(seed, map_ref)))
    return seed, map_dir, scen_path
