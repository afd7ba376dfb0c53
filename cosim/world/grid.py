"""Occupancy grid with its own pixel <-> world transform.

Cell (row 0, col 0) is the top-left pixel. Its centre sits at world
``origin_xy_m``; columns grow towards +x, rows towards -y (world y is up).
Every conversion between cells and world metres goes through this class.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.world.codes import Code

GRID_PNG = "grid.png"
GRID_JSON = "grid.json"
ZONES_PNG = "zones.png"
FORMAT_VERSION = 1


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

    # -- files -------------------------------------------------------------
    def save(self, folder: str | Path) -> Path:
        """Write ``grid.png`` (lossless codes), ``zones.png`` (16-bit) and ``grid.json``."""
        import cv2  # here, not at the top: a grid in memory (the traffic bridge's) needs no OpenCV

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(folder / GRID_PNG), self.codes):
            raise OSError(f"could not write {folder / GRID_PNG}")
        if self.zone_index is not None:
            if not cv2.imwrite(str(folder / ZONES_PNG), self.zone_index):
                raise OSError(f"could not write {folder / ZONES_PNG}")
        meta = {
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
        (folder / GRID_JSON).write_text(json.dumps(meta, indent=1))
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> "OccupancyGrid":
        """Read a grid written by :meth:`save`; errors name the file and the fix."""
        import cv2

        folder = Path(folder)
        meta_path, png_path = folder / GRID_JSON, folder / GRID_PNG
        for p in (meta_path, png_path):
            if not p.is_file():
                raise FileNotFoundError(
                    f"{p} not found: a map folder needs {GRID_PNG} and {GRID_JSON} "
                    "(make one with `cosim import` or maps/make_maps.py)")
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{meta_path}: not valid JSON ({e})") from e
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
