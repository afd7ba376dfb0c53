"""Polygon rasterisation on pixel grids (vectorised numpy, no per-pixel Python loops).

Pixel coordinates are ``[col, row]``, 0-based, with integer values at pixel
centres (pixel ``(c, r)`` spans ``c-0.5 .. c+0.5``). A pixel belongs to a
polygon when its centre lies inside the polygon or on its boundary (the seed's
``inpolygon`` rule), so two polygons sharing an edge both own the pixels whose
centres are on it.
"""

from __future__ import annotations

import numpy as np

from cosim.world.polyline import segment_lengths

#: Distance (pixels) below which a pixel centre counts as lying on an edge.
_ON_EDGE_TOL_PX = 1e-9


def polygon_area_px(polygon_px: np.ndarray) -> float:
    """Unsigned area (pixel units) of a simple polygon given as (k, 2) [col, row] vertices."""
    p = np.asarray(polygon_px, dtype=float)
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """True for points (N, 2) inside or on the boundary of polygon (k, 2); even-odd rule.

    Loops over the k edges only; every edge is tested against all points at once.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ValueError(f"polygon must be (k, 2), got shape {poly.shape}")
    if len(poly) and np.array_equal(poly[0], poly[-1]):
        poly = poly[:-1]
    px, py = pts[:, 0], pts[:, 1]
    inside = np.zeros(len(pts), dtype=bool)
    on_edge = np.zeros(len(pts), dtype=bool)
    k = len(poly)
    for i in range(k):
        ax, ay = poly[i]
        bx, by = poly[(i + 1) % k]
        # crossing number: edge straddles the horizontal line through the point, to its right
        straddles = (ay > py) != (by > py)
        if by != ay:
            x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
            inside ^= straddles & (px < x_cross)
        # on the segment: collinear and within its extent
        dx, dy = bx - ax, by - ay
        seg_len = np.hypot(dx, dy)
        if seg_len == 0.0:
            on_edge |= (np.abs(px - ax) <= _ON_EDGE_TOL_PX) & (np.abs(py - ay) <= _ON_EDGE_TOL_PX)
            continue
        cross = (px - ax) * dy - (py - ay) * dx
        dot = (px - ax) * dx + (py - ay) * dy
        on_edge |= (np.abs(cross) <= _ON_EDGE_TOL_PX * seg_len) & (dot >= -_ON_EDGE_TOL_PX) & (
            dot <= seg_len * seg_len + _ON_EDGE_TOL_PX)
    return inside | on_edge


def polygon_mask(polygon_px: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Boolean (H, W) mask of the pixels whose centres are inside or on ``polygon_px`` ([col, row]).

    Only the polygon's bounding box is tested; parts outside the image are clipped.
    """
    h, w = shape
    mask = np.zeros((h, w), dtype=bool)
    poly = np.asarray(polygon_px, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) == 0:
        raise ValueError(f"polygon must be a non-empty (k, 2) array of [col, row], got shape {poly.shape}")
    c0 = max(0, int(np.ceil(poly[:, 0].min() - _ON_EDGE_TOL_PX)))
    c1 = min(w - 1, int(np.floor(poly[:, 0].max() + _ON_EDGE_TOL_PX)))
    r0 = max(0, int(np.ceil(poly[:, 1].min() - _ON_EDGE_TOL_PX)))
    r1 = min(h - 1, int(np.floor(poly[:, 1].max() + _ON_EDGE_TOL_PX)))
    if c1 < c0 or r1 < r0:
        return mask
    cols, rows = np.meshgrid(np.arange(c0, c1 + 1, dtype=float), np.arange(r0, r1 + 1, dtype=float))
    inside = points_in_polygon(np.stack([cols.ravel(), rows.ravel()], axis=-1), poly)
    mask[r0:r1 + 1, c0:c1 + 1] = inside.reshape(cols.shape)
    return mask


def thick_polyline_px(centre_px: np.ndarray, half_width_px: float) -> np.ndarray:
    """Polygon (k, 2) of a strip of half-width ``half_width_px`` around an open polyline.

    Offsets each vertex along the mean normal of its two segments (mitre joint,
    length-corrected), then walks out along one side and back along the other.
    Used by the map generator to draw roads from their centre lines.
    """
    c = np.asarray(centre_px, dtype=float)
    if len(c) < 2:
        raise ValueError("a polyline needs at least two points")
    seg = np.diff(c, axis=0)
    seg_len = segment_lengths(c)[:, None]
    if np.any(seg_len == 0):
        raise ValueError("polyline has repeated consecutive points")
    t = seg / seg_len
    n_seg = np.stack([-t[:, 1], t[:, 0]], axis=-1)
    normals = np.empty_like(c)
    normals[0], normals[-1] = n_seg[0], n_seg[-1]
    if len(c) > 2:
        m = n_seg[:-1] + n_seg[1:]
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        cos_half = np.sum(m * n_seg[1:], axis=1, keepdims=True)
        normals[1:-1] = m / np.maximum(cos_half, 0.2)
    left = c + half_width_px * normals
    right = c - half_width_px * normals
    return np.concatenate([left, right[::-1]], axis=0)
