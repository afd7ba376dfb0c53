"""Picture of a map in the seed's colours, optionally with a scenario's checkpoints (`cosim show`).

Drawn with a colour lookup table over the occupancy codes (one image pixel per grid
cell, enlarged by an integer factor for small maps) and OpenCV primitives, so a
1708 x 1708 map renders in a few tens of milliseconds. Checkpoints are white diamonds;
the start and the goal carry an arrow along their heading; a metre scale bar sits at
the bottom left.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from cosim.world.codes import CODE_COLOURS_RGB
from cosim.world.grid import OccupancyGrid

#: Maps smaller than this (longest side, pixels) are enlarged by an integer factor.
MIN_IMAGE_SIDE_PX = 800
ARROW_LENGTH_M = 8.0
CHECKPOINT_COLOUR = (255, 255, 255)
ARROW_COLOUR = (255, 255, 0)
PEDESTRIAN_COLOUR = (255, 0, 255)
PATH_COLOUR = (255, 220, 0)
EXTRA_BREAKUP_COLOUR = CODE_COLOURS_RGB[6]


def colour_lut() -> np.ndarray:
    """(256, 3) uint8 RGB per occupancy code; unknown codes are dark red so they stand out."""
    lut = np.zeros((256, 3), dtype=np.uint8)
    lut[:] = (128, 0, 0)
    for code, rgb in CODE_COLOURS_RGB.items():
        lut[int(code)] = rgb
    return lut


def nice_length_m(target_m: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``target_m`` (scale-bar lengths)."""
    if target_m <= 0:
        raise ValueError("scale bar target length must be > 0")
    k = math.floor(math.log10(target_m))
    for m in (5, 2, 1):
        if m * 10 ** k <= target_m:
            return float(m * 10 ** k)
    return float(10 ** k)


def image_scale(grid: OccupancyGrid, min_side_px: int = MIN_IMAGE_SIDE_PX) -> int:
    """Integer enlargement so the longest side reaches ``min_side_px`` (1 for large maps)."""
    return max(1, math.ceil(min_side_px / max(grid.height, grid.width)))


class _Canvas:
    """World metres -> image pixels for a grid drawn at ``k`` image pixels per cell."""

    def __init__(self, grid: OccupancyGrid, k: int):
        self.grid, self.k = grid, k

    def px(self, xy: np.ndarray) -> np.ndarray:
        rc = self.grid.world_to_cell_float(np.asarray(xy, dtype=float))
        # cell centre (r, c) sits at image pixel ((c + 0.5) * k - 0.5, (r + 0.5) * k - 0.5)
        return np.stack([(rc[..., 1] + 0.5) * self.k - 0.5, (rc[..., 0] + 0.5) * self.k - 0.5], axis=-1)

    def pt(self, xy: Sequence[float]) -> tuple[int, int]:
        p = self.px(np.asarray(xy, dtype=float))
        return int(round(float(p[0]))), int(round(float(p[1])))

    def metres(self, d_m: float) -> float:
        return d_m / self.grid.resolution_m * self.k


def render_map(grid: OccupancyGrid, checkpoints_xy_m: np.ndarray | None = None,
               start_heading_deg: float | None = None, end_heading_deg: float | None = None,
               pedestrians_xy_m: np.ndarray | None = None, extra_breakups_xy_m: list[np.ndarray] | None = None,
               path_xy_m: np.ndarray | None = None, min_side_px: int = MIN_IMAGE_SIDE_PX) -> np.ndarray:
    """RGB image (H*k, W*k, 3) of the grid in the seed colours, with the overlays given."""
    k = image_scale(grid, min_side_px)
    img = colour_lut()[grid.codes]
    if k > 1:
        img = np.repeat(np.repeat(img, k, axis=0), k, axis=1)
    img = np.ascontiguousarray(img)
    cv = _Canvas(grid, k)
    side = max(img.shape[:2])
    thick = max(1, side // 600)

    for poly in extra_breakups_xy_m or []:
        p = np.round(cv.px(np.asarray(poly, dtype=float))).astype(np.int32)
        cv2.polylines(img, [p], True, EXTRA_BREAKUP_COLOUR, thickness=thick + 1, lineType=cv2.LINE_AA)
    if path_xy_m is not None and len(path_xy_m) > 1:
        p = np.round(cv.px(np.asarray(path_xy_m, dtype=float))).astype(np.int32)
        cv2.polylines(img, [p], False, PATH_COLOUR, thickness=thick, lineType=cv2.LINE_AA)
    if pedestrians_xy_m is not None:
        for xy in np.asarray(pedestrians_xy_m, dtype=float).reshape(-1, 2):
            cv2.circle(img, cv.pt(xy), max(3, int(cv.metres(1.0))), PEDESTRIAN_COLOUR, -1, cv2.LINE_AA)

    if checkpoints_xy_m is not None and len(checkpoints_xy_m):
        cps = np.asarray(checkpoints_xy_m, dtype=float).reshape(-1, 2)
        r = max(6, side // 110, int(round(cv.metres(1.5))))
        arrow_px = max(4 * r, side / 20, cv.metres(ARROW_LENGTH_M))
        for i, xy in enumerate(cps):
            heading = start_heading_deg if i == 0 else end_heading_deg if i == len(cps) - 1 else None
            cx, cy = cv.pt(xy)
            if heading is not None:
                a = math.radians(heading)
                tip = (int(round(cx + arrow_px * math.cos(a))), int(round(cy - arrow_px * math.sin(a))))
                cv2.arrowedLine(img, (cx, cy), tip, ARROW_COLOUR, thick + 1, cv2.LINE_AA, tipLength=0.3)
            diamond = np.array([[cx, cy - r], [cx + r, cy], [cx, cy + r], [cx - r, cy]], dtype=np.int32)
            cv2.fillPoly(img, [diamond], CHECKPOINT_COLOUR, cv2.LINE_AA)
            cv2.polylines(img, [diamond], True, (0, 0, 0), 1, cv2.LINE_AA)
            label = "S" if i == 0 else "G" if i == len(cps) - 1 else str(i)
            _text(img, label, (cx + r + 2, cy - r - 2), side)

    _scale_bar(img, grid, cv, side)
    return img


def _text(img: np.ndarray, text: str, org: tuple[int, int], side: int, colour=(255, 255, 255)) -> None:
    scale = max(0.4, side / 1500)
    th = max(1, int(round(scale * 1.5)))
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), th + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, th, cv2.LINE_AA)


def _scale_bar(img: np.ndarray, grid: OccupancyGrid, cv: _Canvas, side: int) -> None:
    h, w = img.shape[:2]
    length_m = nice_length_m(0.2 * grid.extent_m[0])
    length_px = int(round(cv.metres(length_m)))
    margin = max(10, side // 50)
    bar_h = max(4, side // 150)
    x0, y1 = margin, h - margin
    # white bar with a black rim (no filled backdrop, so the map under it stays visible)
    cv2.rectangle(img, (x0 - 1, y1 - bar_h - 1), (x0 + length_px + 1, y1 + 1), (0, 0, 0), 2)
    cv2.rectangle(img, (x0, y1 - bar_h), (x0 + length_px, y1), (255, 255, 255), -1)
    label = f"{length_m:g} m"
    _text(img, label, (x0, y1 - bar_h - 4), side)


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ValueError(f"{p}: the picture is written as PNG; give a file name ending in .png")
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {p}")
    return p
