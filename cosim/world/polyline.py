"""Polyline geometry in the world frame: segment lengths, arc length, points along, projection,
tails, outlines and the straightest point near an arc length.

The one place for these: every part that walks a path, a lane or a road centre
line uses them, so arc lengths agree to the bit wherever they are computed.
Pure functions; arrays are (N, 2) float, metres.
"""

from __future__ import annotations

import numpy as np


def segment_lengths(xy: np.ndarray) -> np.ndarray:
    """Length of each of the N-1 segments of an (N, 2) polyline."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return np.zeros(0)
    return np.hypot(*np.diff(xy, axis=0).T)


def arc_length(xy: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each vertex, starting at 0 (N values; empty for an empty polyline)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(segment_lengths(xy))])


def polyline_length(xy: np.ndarray) -> float:
    """Total length of a polyline (0 for fewer than two points)."""
    return float(segment_lengths(xy).sum())


def point_at_arc_length(xy: np.ndarray, s_m: float) -> np.ndarray:
    """The point at arc length ``s_m`` along the polyline (clamped to its ends)."""
    xy = np.asarray(xy, dtype=float)
    s = arc_length(xy)
    return np.array([np.interp(s_m, s, xy[:, 0]), np.interp(s_m, s, xy[:, 1])])


def project_point(xy: np.ndarray, p: np.ndarray) -> tuple[float, float, int, np.ndarray]:
    """Nearest point of a polyline to ``p``: (distance, arc length of the foot, segment index, foot point)."""
    xy = np.asarray(xy, dtype=float)
    p = np.asarray(p, dtype=float)
    a, b = xy[:-1], xy[1:]
    d = b - a
    l2 = np.maximum(np.sum(d * d, axis=1), 1e-12)
    t = np.clip(np.sum((p - a) * d, axis=1) / l2, 0.0, 1.0)
    foot = a + t[:, None] * d
    dist = np.linalg.norm(foot - p, axis=1)
    i = int(np.argmin(dist))
    seglen = np.sqrt(l2)
    s = float(seglen[:i].sum() + t[i] * seglen[i])
    return float(dist[i]), s, i, foot[i]


def point_at_fraction(xy: np.ndarray, fraction: float) -> np.ndarray:
    """The point ``fraction`` (0..1) of the way along the polyline, by arc length."""
    xy = np.asarray(xy, dtype=float)
    s = arc_length(xy)
    s_m = fraction * s[-1]
    return np.array([np.interp(s_m, s, xy[:, 0]), np.interp(s_m, s, xy[:, 1])])


def polyline_tail(xy: np.ndarray, length_m: float) -> np.ndarray:
    """The last ``length_m`` of a polyline (the whole of it when shorter)."""
    xy = np.asarray(xy, dtype=float)
    seg = segment_lengths(xy)
    total = float(seg.sum())
    if total <= length_m:
        return xy
    s = arc_length(xy)
    s_start = total - length_m
    i = int(np.searchsorted(s, s_start, side="right")) - 1
    f = (s_start - s[i]) / seg[i] if seg[i] > 0 else 0.0
    start = xy[i] + f * (xy[i + 1] - xy[i])
    return np.concatenate([[start], xy[i + 1:]])


def polyline_outline(xy: np.ndarray, width_m: float) -> np.ndarray:
    """Closed outline (2N, 2) of a polyline widened to ``width_m`` (mitred joints, flat ends)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        raise ValueError("a polyline needs two points")
    d = np.diff(xy, axis=0)
    n = segment_lengths(xy)[:, None]
    n[n == 0] = 1.0
    t = d / n
    normals = np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normals per segment
    vn = np.empty_like(xy)
    vn[0], vn[-1] = normals[0], normals[-1]
    if len(xy) > 2:
        m = normals[:-1] + normals[1:]
        ml = np.linalg.norm(m, axis=1, keepdims=True)
        ml[ml < 1e-9] = 1.0
        m = m / ml
        cos = np.clip(np.sum(m * normals[1:], axis=1, keepdims=True), 0.3, 1.0)  # cap the mitre at ~3.3x
        vn[1:-1] = m / cos
    h = 0.5 * width_m
    return np.concatenate([xy + h * vn, (xy - h * vn)[::-1]])


def straightest_point_near(xy: np.ndarray, s_target_m: float, reach: float = 0.25,
                           window_m: float = 8.0) -> np.ndarray:
    """The point within ``reach`` (share of the length) of arc length ``s_target_m`` where the polyline is straightest.

    Straightness is the heading change within ``window_m`` either side (candidates every metre, a
    small penalty per metre away from ``s_target_m``). Cutting a road in a bend leaves netconvert a
    sharp turn at the new junction.
    """
    xy = np.asarray(xy, dtype=float)
    s = arc_length(xy)
    total = s[-1]
    heading = np.unwrap(np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0])))
    turn = np.abs(np.diff(heading))                     # at inner vertices 1..N-2
    s_turn = s[1:-1]
    lo, hi = max(window_m, s_target_m - reach * total), min(total - window_m, s_target_m + reach * total)
    if hi <= lo:
        return point_at_fraction(xy, s_target_m / total)
    cands = np.arange(lo, hi + 1e-9, 1.0)
    score = [float(turn[np.abs(s_turn - c) <= window_m].sum()) + 1e-3 * abs(c - s_target_m) for c in cands]
    c = float(cands[int(np.argmin(score))])
    return point_at_fraction(xy, c / total)
