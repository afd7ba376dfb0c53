"""Polyline geometry in the world frame: segment lengths, arc length, points along, projection.

The one place for these: every part that walks a path, a lane or a road centre
line uses them, so arc lengths agree to the bit wherever they are computed.
Arrays are (N, 2) float, metres.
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
