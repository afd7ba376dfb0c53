"""Picture of a map in the seed's colours, optionally with a scenario's checkpoints (`cosim show`).

Drawn with a colour lookup table over the occupancy codes (one image pixel per grid
cell, enlarged by an integer factor for small maps, averaged down for large ones) and
OpenCV primitives, so a 1708 x 1708 map renders in a few tens of milliseconds. A window
crops a large map to what matters. Checkpoints are white diamonds; the start and the
goal carry an arrow along their heading and its value; the lanes of a net carry small
arrows along their direction and the streets their names; the occupancy legend sits at
the top right, a metre scale bar at the bottom left, and axes in world metres around it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from cosim.world.codes import CODE_COLOURS_RGB
from cosim.world.grid import OccupancyGrid
from cosim.world.polyline import arc_length, point_at_arc_length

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


#: the longest side of a picture: a larger map (or window) is drawn smaller (averaged colours)
MAX_IMAGE_SIDE_PX = 2400
LANE_ARROW_COLOUR = (255, 255, 255)
STREET_LABEL_COLOUR = (255, 255, 160)
AXES_BACKGROUND = (255, 255, 255)


def crop_grid(grid: OccupancyGrid, window_xy_m: tuple[float, float, float, float]) -> OccupancyGrid:
    """The part of ``grid`` inside (xmin, ymin, xmax, ymax) world metres (clipped to the map), same transform."""
    x0, y0, x1, y1 = window_xy_m
    r0, c0 = grid.world_to_cell(np.array([x0, y1]))
    r1, c1 = grid.world_to_cell(np.array([x1, y0]))
    r0, c0 = max(0, int(r0)), max(0, int(c0))
    r1, c1 = min(grid.height - 1, int(r1)), min(grid.width - 1, int(c1))
    if r1 < r0 or c1 < c0:
        raise ValueError(f"the window x {x0:.1f}..{x1:.1f}, y {y0:.1f}..{y1:.1f} m lies outside map {grid.name!r} "
                         f"(x {grid.bounds_xy_m[0]:.1f}..{grid.bounds_xy_m[2]:.1f}, "
                         f"y {grid.bounds_xy_m[1]:.1f}..{grid.bounds_xy_m[3]:.1f} m)")
    origin = grid.cell_to_world(np.array([r0, c0], float))
    return OccupancyGrid(codes=grid.codes[r0:r1 + 1, c0:c1 + 1], resolution_m=grid.resolution_m,
                         origin_xy_m=(float(origin[0]), float(origin[1])), name=grid.name,
                         georeference=grid.georeference)


def render_map(grid: OccupancyGrid, checkpoints_xy_m: np.ndarray | None = None,
               start_heading_deg: float | None = None, end_heading_deg: float | None = None,
               pedestrians_xy_m: np.ndarray | None = None, extra_breakups_xy_m: list[np.ndarray] | None = None,
               path_xy_m: np.ndarray | None = None, min_side_px: int = MIN_IMAGE_SIDE_PX,
               window_xy_m: tuple[float, float, float, float] | None = None, lanes=None,
               street_labels: list[tuple[str, np.ndarray]] | None = None, axes: bool = True,
               title: str = "") -> np.ndarray:
    """RGB image of the grid in the seed colours with the overlays given: the occupancy legend, a scale bar,
    and (``axes``) world-metre axes around it.

    ``window_xy_m`` crops to (xmin, ymin, xmax, ymax) m; ``lanes`` (a LaneNetwork) adds an arrow along
    each car lane's direction, ``street_labels`` (name, world xy) the street names.
    """
    from cosim.report.legend import codes_in, draw_occupancy_legend

    if window_xy_m is not None:
        grid = crop_grid(grid, window_xy_m)
    k = float(image_scale(grid, min_side_px))
    img = colour_lut()[grid.codes]
    if max(grid.height, grid.width) > MAX_IMAGE_SIDE_PX:
        k = MAX_IMAGE_SIDE_PX / max(grid.height, grid.width)
        img = cv2.resize(img, (max(1, round(grid.width * k)), max(1, round(grid.height * k))),
                         interpolation=cv2.INTER_AREA)
    elif k > 1:
        img = np.repeat(np.repeat(img, int(k), axis=0), int(k), axis=1)
    img = np.ascontiguousarray(img)
    cv = _Canvas(grid, k)
    side = max(img.shape[:2])
    thick = max(1, side // 600)

    for poly in extra_breakups_xy_m or []:
        p = np.round(cv.px(np.asarray(poly, dtype=float))).astype(np.int32)
        cv2.polylines(img, [p], True, EXTRA_BREAKUP_COLOUR, thickness=thick + 1, lineType=cv2.LINE_AA)
    if lanes is not None:
        _lane_arrows(img, grid, cv, lanes, side)
    if path_xy_m is not None and len(path_xy_m) > 1:
        p = np.round(cv.px(np.asarray(path_xy_m, dtype=float))).astype(np.int32)
        cv2.polylines(img, [p], False, PATH_COLOUR, thickness=thick + 1, lineType=cv2.LINE_AA)
    if pedestrians_xy_m is not None:
        for xy in np.asarray(pedestrians_xy_m, dtype=float).reshape(-1, 2):
            cv2.circle(img, cv.pt(xy), max(3, int(cv.metres(1.0))), PEDESTRIAN_COLOUR, -1, cv2.LINE_AA)
    for name, xy in street_labels or []:
        if bool(grid.contains(np.asarray(xy, float))):
            x, y = cv.pt(xy)
            _text(img, name, (x + 4, y + int(max(0.4, side / 1500) * 40)), side, STREET_LABEL_COLOUR)  # below it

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
                cv2.arrowedLine(img, (cx, cy), tip, (0, 0, 0), thick + 3, cv2.LINE_AA, tipLength=0.3)
                cv2.arrowedLine(img, (cx, cy), tip, ARROW_COLOUR, thick + 1, cv2.LINE_AA, tipLength=0.3)
            diamond = np.array([[cx, cy - r], [cx + r, cy], [cx, cy + r], [cx - r, cy]], dtype=np.int32)
            cv2.fillPoly(img, [diamond], CHECKPOINT_COLOUR, cv2.LINE_AA)
            cv2.polylines(img, [diamond], True, (0, 0, 0), 1, cv2.LINE_AA)
            label = "S" if i == 0 else "G" if i == len(cps) - 1 else str(i)
            if heading is not None:
                label += f" {heading:.0f} deg"
            _text(img, label, (cx + r + 2, cy - r - 2), side)

    draw_occupancy_legend(img, codes_in(grid.codes), corner=_free_corner(img.shape, cv, checkpoints_xy_m, path_xy_m))
    _scale_bar(img, grid, cv, side)
    return _with_axes(img, grid, cv, title) if axes else img


def _free_corner(shape, cv: _Canvas, checkpoints_xy_m, path_xy_m) -> str:
    """The image corner farthest from the checkpoints and the path (where the legend hides nothing of them)."""
    pts = [np.asarray(a, float).reshape(-1, 2) for a in (checkpoints_xy_m, path_xy_m) if a is not None and len(a)]
    if not pts:
        return "top-right"
    px = cv.px(np.vstack(pts))
    h, w = shape[:2]
    corners = {"top-right": (w, 0), "top-left": (0, 0), "bottom-right": (w, h), "bottom-left": (0, h)}
    # the scale bar sits at the bottom left: that corner only when nothing else is free
    score = {c: float(np.min(np.hypot(px[:, 0] - x, px[:, 1] - y))) * (0.5 if c == "bottom-left" else 1.0)
             for c, (x, y) in corners.items()}
    return max(score, key=score.get)


def _lane_arrows(img: np.ndarray, grid: OccupancyGrid, cv: _Canvas, lanes, side: int) -> None:
    """A small arrow along each normal car lane's direction, every few tens of metres (at least one per lane)."""
    spacing_m = max(20.0, 0.08 * max(grid.extent_m))
    length_px = max(10.0, min(cv.metres(4.0), side / 40))
    thick = max(1, side // 900)
    x0, y0, x1, y1 = grid.bounds_xy_m
    for row in np.flatnonzero(~np.asarray(lanes.lane_internal)):
        shape = lanes.shape(int(row))
        if len(shape) < 2 or shape[:, 0].max() < x0 or shape[:, 0].min() > x1 or shape[:, 1].max() < y0 \
                or shape[:, 1].min() > y1:
            continue
        s = arc_length(shape)
        for at in np.arange(min(0.5 * s[-1], 0.5 * spacing_m), s[-1], spacing_m):
            p = point_at_arc_length(shape, float(at))
            if not bool(grid.contains(p)):
                continue
            j = int(np.clip(np.searchsorted(s, at, side="right") - 1, 0, len(shape) - 2))
            d = shape[j + 1] - shape[j]
            u = d / max(float(np.hypot(*d)), 1e-9)
            tail, tip = cv.px(p - 0.5 * u * length_px / cv.metres(1.0)), cv.px(p + 0.5 * u * length_px / cv.metres(1.0))
            cv2.arrowedLine(img, tuple(int(round(v)) for v in tail), tuple(int(round(v)) for v in tip),
                            LANE_ARROW_COLOUR, thick, cv2.LINE_AA, tipLength=0.45)


def _with_axes(img: np.ndarray, grid: OccupancyGrid, cv: _Canvas, title: str) -> np.ndarray:
    """The picture inside a white frame with x and y axes in world metres (ticks every 1, 2 or 5 x 10^k m)."""
    h, w = img.shape[:2]
    scale = max(0.45, max(h, w) / 2000)
    th = max(1, int(round(scale * 1.6)))
    font = cv2.FONT_HERSHEY_SIMPLEX
    x0, y0, x1, y1 = grid.bounds_xy_m
    step = nice_length_m(max(x1 - x0, y1 - y0) / 6)
    xs = np.arange(math.ceil(x0 / step) * step, x1 + 1e-9, step)
    ys = np.arange(math.ceil(y0 / step) * step, y1 + 1e-9, step)
    label_w = max(cv2.getTextSize(f"{v:g}", font, scale, th)[0][0] for v in np.concatenate([ys, [0.0]]))
    text_h = cv2.getTextSize("0", font, scale, th)[0][1]
    tick = max(5, int(8 * scale))
    left, bottom = label_w + 3 * text_h + 2 * tick, 4 * text_h + 2 * tick
    top = 3 * text_h if title else text_h + tick
    right = max(label_w // 2, tick) + text_h
    out = np.full((h + top + bottom, w + left + right, 3), AXES_BACKGROUND, np.uint8)
    out[top:top + h, left:left + w] = img
    cv2.rectangle(out, (left - 1, top - 1), (left + w, top + h), (0, 0, 0), 1)
    black = (0, 0, 0)
    for x in xs:
        px = left + int(round(float(cv.px(np.array([x, y0]))[0])))
        cv2.line(out, (px, top + h), (px, top + h + tick), black, th)
        tw = cv2.getTextSize(f"{x:g}", font, scale, th)[0][0]
        cv2.putText(out, f"{x:g}", (px - tw // 2, top + h + tick + text_h + tick), font, scale, black, th, cv2.LINE_AA)
    for y in ys:
        py = top + int(round(float(cv.px(np.array([x0, y]))[1])))
        cv2.line(out, (left - tick, py), (left - 1, py), black, th)
        tw = cv2.getTextSize(f"{y:g}", font, scale, th)[0][0]
        cv2.putText(out, f"{y:g}", (left - tick - 4 - tw, py + text_h // 2), font, scale, black, th, cv2.LINE_AA)
    xl = "x (m, east)"
    tw = cv2.getTextSize(xl, font, scale, th)[0][0]
    cv2.putText(out, xl, (left + (w - tw) // 2, top + h + bottom - text_h // 2), font, scale, black, th, cv2.LINE_AA)
    cv2.putText(out, "y (m, north)", (text_h // 2, top - max(2, text_h // 2)), font, scale, black, th, cv2.LINE_AA)
    if title:
        cv2.putText(out, title, (left + text_h * 6, int(1.7 * text_h)), font, scale, black, th, cv2.LINE_AA)
    return out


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
