"""Occupancy grid with its own pixel <-> world transform.

Cell (row 0, col 0) is the top-left pixel. Its centre sits at world
``origin_xy_m``; columns grow towards +x, rows towards -y (world y is up).
Every conversion between cells and world metres goes through this class.
"""

from __future__ import annotations

import json
import math
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.world.codes import Code
from cosim.world.grid_tiles import TILE_PX, TiledArray, copy_layer

GRID_PNG = "grid.png"
GRID_JSON = "grid.json"
ZONES_PNG = "zones.png"
FORMAT_VERSION = 1
#: ``grid.json``'s "storage" of a tiled grid (:class:`TiledGrid`); PNG grids have none
TILED_STORAGE = "tiles"
CODES_STEM, ZONES_STEM = "codes", "zones"


@dataclass(frozen=True)
class Zone:
    """A marked region of the map (crosswalk, light, stop, speed limit, GPS breakup).

    ``index`` is the value the zone has in :attr:`OccupancyGrid.zone_index`
    (1-based; 0 means no zone). Optional links: ``tls_id``/``link_index`` tie a
    light zone to a SUMO traffic light; ``speed_limit_kmh`` for a speed zone.
    """

    index: int
    code: int
    name: str = ""
    polygon_xy_m: tuple[tuple[float, float], ...] = ()
    tls_id: str | None = None
    link_index: int | None = None
    speed_limit_kmh: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "code": int(self.code),
            "name": self.name,
            "polygon_xy_m": [list(p) for p in self.polygon_xy_m],
            "tls_id": self.tls_id,
            "link_index": self.link_index,
            "speed_limit_kmh": self.speed_limit_kmh,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "Zone":
        return cls(
            index=int(d["index"]),
            code=int(d["code"]),
            name=d.get("name", ""),
            polygon_xy_m=tuple((float(x), float(y)) for x, y in d.get("polygon_xy_m", [])),
            tls_id=d.get("tls_id"),
            link_index=d.get("link_index"),
            speed_limit_kmh=d.get("speed_limit_kmh"),
        )


@dataclass
class OccupancyGrid:
    """Occupancy codes (``uint8``, H x W) plus the transform to world metres."""

    codes: np.ndarray
    resolution_m: float
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    name: str = ""
    zones: list[Zone] = field(default_factory=list)
    #: Per-cell zone index (``uint16``, 0 = none), same shape as ``codes``; optional.
    zone_index: np.ndarray | None = None
    #: How world metres map to latitude/longitude (see ``cosim.world.georef``), or None.
    georeference: dict[str, Any] | None = None
    #: Free-form provenance (source file, tool, parameters).
    source: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.codes = np.ascontiguousarray(self.codes, dtype=np.uint8)
        if self.codes.ndim != 2:
            raise ValueError(f"occupancy codes must be 2-D, got shape {self.codes.shape}")
        if not self.resolution_m > 0:
            raise ValueError(f"grid resolution must be > 0 m, got {self.resolution_m}")
        if self.zone_index is not None:
            self.zone_index = np.ascontiguousarray(self.zone_index, dtype=np.uint16)
            if self.zone_index.shape != self.codes.shape:
                raise ValueError("zone_index must have the shape of codes")
        self.origin_xy_m = (float(self.origin_xy_m[0]), float(self.origin_xy_m[1]))

    # -- shape -------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.codes.shape  # type: ignore[return-value]

    @property
    def height(self) -> int:
        return self.codes.shape[0]

    @property
    def width(self) -> int:
        return self.codes.shape[1]

    @property
    def extent_m(self) -> tuple[float, float]:
        """Width and height in metres."""
        return self.width * self.resolution_m, self.height * self.resolution_m

    @property
    def bounds_xy_m(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the cell edges in world metres."""
        x0, y0 = self.origin_xy_m
        h = 0.5 * self.resolution_m
        return (x0 - h, y0 - (self.height - 1) * self.resolution_m - h,
                x0 + (self.width - 1) * self.resolution_m + h, y0 + h)

    # -- transform ---------------------------------------------------------
    def world_to_cell_float(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) -> fractional (row, col) (..., 2); no rounding."""
        xy = np.asarray(xy, dtype=float)
        col = (xy[..., 0] - self.origin_xy_m[0]) / self.resolution_m
        row = (self.origin_xy_m[1] - xy[..., 1]) / self.resolution_m
        return np.stack([row, col], axis=-1)

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) -> integer (row, col) of the containing cell (unclipped)."""
        return np.floor(self.world_to_cell_float(xy) + 0.5).astype(np.int64)

    def world_to_cell_scalar(self, x_m: float, y_m: float) -> tuple[int, int]:
        """One world point -> (row, col), as ``world_to_cell`` to the bit; plain floats, for the per-tick path."""
        col = math.floor((x_m - self.origin_xy_m[0]) / self.resolution_m + 0.5)
        row = math.floor((self.origin_xy_m[1] - y_m) / self.resolution_m + 0.5)
        return row, col

    def cell_to_world(self, rc: np.ndarray) -> np.ndarray:
        """(row, col) (..., 2), integer or fractional -> world xy of that point (cell centres at integers)."""
        rc = np.asarray(rc, dtype=float)
        x = self.origin_xy_m[0] + rc[..., 1] * self.resolution_m
        y = self.origin_xy_m[1] - rc[..., 0] * self.resolution_m
        return np.stack([x, y], axis=-1)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """True where a world point falls on a cell of the grid."""
        rc = self.world_to_cell(xy)
        return (rc[..., 0] >= 0) & (rc[..., 0] < self.height) & (rc[..., 1] >= 0) & (rc[..., 1] < self.width)

    def lookup(self, xy: np.ndarray, outside: int = Code.OFF_ROAD, layer: np.ndarray | None = None) -> np.ndarray:
        """Codes at world points (..., 2); points off the grid read ``outside``.

        ``layer`` reads another array of the grid's shape instead of ``codes``
        (e.g. a dynamic layer with persons painted in).
        """
        src = self.codes if layer is None else layer
        rc = self.world_to_cell(xy)
        r, c = rc[..., 0], rc[..., 1]
        inside = (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)
        out = np.full(r.shape, outside, dtype=src.dtype)
        out[inside] = src[r[inside], c[inside]]
        return out

    def zone_at(self, xy: np.ndarray) -> np.ndarray:
        """Zone index (0 = none) at world points."""
        if self.zone_index is None:
            return np.zeros(np.asarray(xy).shape[:-1], dtype=np.uint16)
        return self.lookup(xy, outside=0, layer=self.zone_index)

    def zone(self, index: int) -> Zone:
        for z in self.zones:
            if z.index == index:
                return z
        raise KeyError(f"grid {self.name!r} has no zone {index}")

    def drivable(self) -> np.ndarray:
        """Boolean mask of cells a car may occupy (every non-zero code)."""
        return self.codes != Code.OFF_ROAD

    # -- windows -----------------------------------------------------------
    def cell_window(self, r0: int, r1: int, c0: int, c1: int) -> "OccupancyGrid":
        """The cells [r0:r1, c0:c1] (clipped to the grid) as a grid of their own, with the origin moved.

        Its codes and zone index equal the slices of this grid's, bit for bit; zones, georeference and
        source are shared. A window of a :class:`TiledGrid` reads only the tiles it covers.
        """
        r0, c0 = max(0, int(r0)), max(0, int(c0))
        r1, c1 = max(r0, min(self.height, int(r1))), max(c0, min(self.width, int(c1)))
        res = self.resolution_m
        return OccupancyGrid(codes=self.codes[r0:r1, c0:c1], resolution_m=res,
                             origin_xy_m=(self.origin_xy_m[0] + c0 * res, self.origin_xy_m[1] - r0 * res),
                             name=self.name, zones=self.zones,
                             zone_index=None if self.zone_index is None else self.zone_index[r0:r1, c0:c1],
                             georeference=self.georeference, source=self.source)

    def window_cells(self, xmin: float, ymin: float, xmax: float, ymax: float) -> tuple[int, int, int, int]:
        """(r0, r1, c0, c1) of the cells covering a world box, clipped to the grid."""
        (ra, ca), (rb, cb) = self.world_to_cell(np.array([[xmin, ymax], [xmax, ymin]], float))
        r0, c0 = max(0, int(min(ra, rb))), max(0, int(min(ca, cb)))
        r1 = min(self.height, int(max(ra, rb)) + 1)
        c1 = min(self.width, int(max(ca, cb)) + 1)
        return r0, max(r0, r1), c0, max(c0, c1)

    def window(self, xmin: float, ymin: float, xmax: float, ymax: float) -> "OccupancyGrid":
        """The cells covering the world box (xmin, ymin)-(xmax, ymax) m, clipped to the grid (see cell_window)."""
        return self.cell_window(*self.window_cells(xmin, ymin, xmax, ymax))

    def around(self, xy: np.ndarray, margin_m: float) -> "OccupancyGrid":
        """The window around points (N, 2) grown by ``margin_m`` (a route's corridor box)."""
        p = np.asarray(xy, float).reshape(-1, 2)
        lo, hi = p.min(axis=0) - margin_m, p.max(axis=0) + margin_m
        return self.window(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def overview(self, max_side_cells: int, box_xy_m: tuple[float, float, float, float] | None = None
                 ) -> "OccupancyGrid":
        """The grid (or its window ``box_xy_m``) at a coarser resolution, at most ``max_side_cells`` a side: a
        picture of a large map.

        Each cell is a k x k block of this grid holding the block's largest code (a road a cell wide stays in
        the picture), with the block's transform. Read a band of k rows at a time, so a tiled map is never
        held whole. No zone index: an overview is for drawing.
        """
        r0, r1, c0, c1 = (self.window_cells(*box_xy_m) if box_xy_m is not None
                          else (0, self.height, 0, self.width))
        rows, cols = r1 - r0, c1 - c0
        k = max(1, math.ceil(max(rows, cols) / max(1, int(max_side_cells))))
        if k == 1:
            return self.cell_window(r0, r1, c0, c1)
        h, w = math.ceil(rows / k), math.ceil(cols / k)
        out = np.zeros((h, w), np.uint8)
        band = np.zeros((k, w * k), np.uint8)
        release_every = max(1, self.codes.tile_px // k) if self.tiled else 0  # bands a tile row
        for i in range(h):
            a, b = r0 + i * k, min(r1, r0 + (i + 1) * k)
            band[:] = 0
            band[:b - a, :cols] = self.codes[a:b, c0:c1]
            out[i] = band.reshape(k, w, k).max(axis=(0, 2))
            if release_every and (i + 1) % release_every == 0:
                self.codes.release_pages()  # the tile rows passed: memory holds a band, not the map
        res = self.resolution_m
        shift = 0.5 * (k - 1) * res
        return OccupancyGrid(codes=out, resolution_m=k * res,
                             origin_xy_m=(self.origin_xy_m[0] + c0 * res + shift, self.origin_xy_m[1] - r0 * res - shift),
                             name=self.name, zones=self.zones, georeference=self.georeference, source=self.source)

    def code_counts(self) -> np.ndarray:
        """Cells per occupancy code (index = code, at least 8 entries)."""
        return np.bincount(np.asarray(self.codes).ravel(), minlength=8)

    @property
    def tiled(self) -> bool:
        """True when the cells live on disk as tiles (:class:`TiledGrid`), read window by window."""
        return False

    # -- files -------------------------------------------------------------
    def save(self, folder: str | Path) -> Path:
        """Write ``grid.png`` (lossless codes), ``zones.png`` (16-bit) and ``grid.json``."""
        import cv2  # here, not at the top: a grid in memory (the traffic bridge's) needs no OpenCV

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for stale in (CODES_STEM, ZONES_STEM):  # a PNG grid replacing a tiled one
            for f in folder.glob(f"{stale}.*"):
                f.unlink()
        if not cv2.imwrite(str(folder / GRID_PNG), np.asarray(self.codes)):
            raise OSError(f"could not write {folder / GRID_PNG}")
        if self.zone_index is not None:
            if not cv2.imwrite(str(folder / ZONES_PNG), self.zone_index):
                raise OSError(f"could not write {folder / ZONES_PNG}")
        (folder / GRID_JSON).write_text(json.dumps(self._meta(), indent=1))
        return folder

    def _meta(self) -> dict[str, Any]:
        return {
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "size_px": {"width": self.width, "height": self.height},
            "resolution_m": self.resolution_m,
            "origin_xy_m": list(self.origin_xy_m),
            "convention": "cell (row 0, col 0) = top-left; its centre is origin_xy_m; +col -> +x, +row -> -y",
            "codes": {int(c): c.name.lower() for c in Code},
            "zones": [z.to_json() for z in self.zones],
            "zones_png": ZONES_PNG if self.zone_index is not None else None,
            "georeference": self.georeference,
            "source": self.source,
        }

    @classmethod
    def load(cls, folder: str | Path) -> "OccupancyGrid":
        """Read a grid written by :meth:`save`; errors name the file and the fix."""
        import cv2

        folder = Path(folder)
        meta_path, png_path = folder / GRID_JSON, folder / GRID_PNG
        meta = None
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text())
            except json.JSONDecodeError as e:
                raise ValueError(f"{meta_path}: not valid JSON ({e})") from e
            if (meta.get("storage") or {}).get("kind") == TILED_STORAGE:
                return TiledGrid.open(folder, meta)
        for p in (meta_path, png_path):
            if not p.is_file():
                raise FileNotFoundError(
                    f"{p} not found: a map folder needs {GRID_PNG} and {GRID_JSON} "
                    "(make one with `cosim import` or maps/make_maps.py)")
        codes = cv2.imread(str(png_path), cv2.IMREAD_UNCHANGED)
        if codes is None or codes.ndim != 2 or codes.dtype != np.uint8:
            raise ValueError(f"{png_path}: expected an 8-bit single-channel PNG of occupancy codes")
        zone_index = None
        if meta.get("zones_png"):
            zpath = folder / meta["zones_png"]
            zone_index = cv2.imread(str(zpath), cv2.IMREAD_UNCHANGED)
            if zone_index is None or zone_index.shape != codes.shape:
                raise ValueError(f"{zpath}: missing or not the size of {png_path}")
        return cls(
            codes=codes,
            resolution_m=float(meta["resolution_m"]),
            origin_xy_m=tuple(meta["origin_xy_m"]),
            name=meta.get("name", folder.name),
            zones=[Zone.from_json(z) for z in meta.get("zones", [])],
            zone_index=zone_index,
            georeference=meta.get("georeference"),
            source=meta.get("source", {}),
        )


@dataclass
class TiledGrid(OccupancyGrid):
    """An :class:`OccupancyGrid` whose codes and zone index are tiles on disk (:mod:`.grid_tiles`).

    ``codes`` and ``zone_index`` are :class:`~cosim.world.grid_tiles.TiledArray` s: indexing reads only
    the tiles touched, so lookups, windows (:meth:`window`) and the per-tick cell reads cost no
    memory that grows with the map. ``np.asarray(grid.codes)`` reads the whole layer, and refuses
    above a campus-sized map. Same transform, codes and zones as a PNG grid.
    """

    folder: Path | None = None
    #: cells per code, counted when the tiles were written (so a report need not read every tile)
    counts: list[int] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.codes, TiledArray) or self.codes.dtype != np.uint8:
            raise ValueError("a TiledGrid's codes are a uint8 TiledArray")
        if not self.resolution_m > 0:
            raise ValueError(f"grid resolution must be > 0 m, got {self.resolution_m}")
        if self.zone_index is not None and self.zone_index.shape != self.codes.shape:
            raise ValueError("zone_index must have the shape of codes")
        self.origin_xy_m = (float(self.origin_xy_m[0]), float(self.origin_xy_m[1]))

    @property
    def tiled(self) -> bool:
        return True

    def drivable(self) -> np.ndarray:
        return np.asarray(self.codes) != Code.OFF_ROAD

    def code_counts(self) -> np.ndarray:
        if self.counts is not None:
            return np.asarray(self.counts, np.int64)
        return self.codes.value_counts(minlength=8)

    @classmethod
    def open(cls, folder: str | Path, meta: dict[str, Any]) -> "TiledGrid":
        """A tiled grid from its folder and parsed ``grid.json`` (errors name the file and the fix)."""
        folder = Path(folder)
        storage = meta["storage"]
        try:
            shape = (int(meta["size_px"]["height"]), int(meta["size_px"]["width"]))
            tile_px = int(storage.get("tile_px", TILE_PX))
            codes = TiledArray(folder, storage.get("codes", CODES_STEM), shape, np.uint8, tile_px)
            zones_stem = storage.get("zones")
            zone_index = TiledArray(folder, zones_stem, shape, np.uint16, tile_px) if zones_stem else None
        except (KeyError, TypeError) as e:
            raise ValueError(f"{folder / GRID_JSON}: incomplete tiled grid description ({e}); re-import the map") from None
        return cls(codes=codes, resolution_m=float(meta["resolution_m"]), origin_xy_m=tuple(meta["origin_xy_m"]),
                   name=meta.get("name", folder.name), zones=[Zone.from_json(z) for z in meta.get("zones", [])],
                   zone_index=zone_index, georeference=meta.get("georeference"), source=meta.get("source", {}),
                   folder=folder)

    def save(self, folder: str | Path) -> Path:
        """Write ``grid.json`` (and copy the tiles when ``folder`` is not where they are)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        if self.codes.folder.resolve() != folder.resolve():
            copy_layer(self.codes.folder, folder, self.codes.stem)
            if self.zone_index is not None:
                copy_layer(self.zone_index.folder, folder, self.zone_index.stem)
        for stale in (GRID_PNG, ZONES_PNG):  # a tiled grid replacing a PNG one
            if (folder / stale).exists():
                (folder / stale).unlink()
        meta = self._meta()
        meta["zones_png"] = None
        meta["storage"] = {"kind": TILED_STORAGE, "tile_px": self.codes.tile_px, "codes": self.codes.stem,
                           "zones": self.zone_index.stem if self.zone_index is not None else None,
                           "code_counts": self.counts}
        (folder / GRID_JSON).write_text(json.dumps(meta, indent=1))
        return folder


#: grids opened by :func:`shared_grid`, alive while someone holds them (the master and its in-process nodes)
_SHARED: "weakref.WeakValueDictionary[tuple, OccupancyGrid]" = weakref.WeakValueDictionary()


def shared_grid(folder: str | Path) -> OccupancyGrid:
    """``OccupancyGrid.load(folder)``, one object per folder (and version of its files) in a process.

    The master and the nodes it runs in its own process read one grid instead of a copy each; callers
    must not change it.
    """
    folder = Path(folder).resolve()
    meta = folder / GRID_JSON
    key = (str(folder), meta.stat().st_mtime_ns if meta.is_file() else 0)
    grid = _SHARED.get(key)
    if grid is None:
        grid = OccupancyGrid.load(folder)
        _SHARED[key] = grid
    return grid
