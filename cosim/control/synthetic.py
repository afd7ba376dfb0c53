"""Reference paths built from straight and circular pieces, for tests and benchmarks.

Samples every ``spacing_m`` of arc length with exact heading and curvature, the
form guidance hands to control (:class:`~cosim.world.state.ReferencePath`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cosim.control.controller import ControlError
from cosim.world.state import ReferencePath, wrap_angle


def line(length_m: float) -> tuple[str, float, float]:
    """A straight piece."""
    return ("line", float(length_m), 0.0)


def arc(radius_m: float, angle_rad: float) -> tuple[str, float, float]:
    """A circular piece: turns left for angle > 0, right for angle < 0."""
    return ("arc", float(radius_m), float(angle_rad))


def path_from_pieces(pieces: Sequence[tuple[str, float, float]], *, start_xy=(0.0, 0.0),
                     start_heading_rad: float = 0.0, spacing_m: float = 0.05) -> ReferencePath:
    """Chain pieces end to end from a start pose and sample them every spacing_m."""
    if spacing_m <= 0:
        raise ControlError(f"path spacing_m must be > 0, got {spacing_m}")
    x, y, h = float(start_xy[0]), float(start_xy[1]), float(start_heading_rad)
    starts, lengths, kinds = [], [], []
    for kind, a, b in pieces:
        if kind == "line":
            length, curv = a, 0.0
        elif kind == "arc":
            if a <= 0:
                raise ControlError(f"arc radius must be > 0, got {a}")
            length, curv = a * abs(b), math.copysign(1.0 / a, b)
        else:
            raise ControlError(f"unknown path piece {kind!r} (use line or arc)")
        if length <= 0:
            raise ControlError(f"path piece {kind} has no length")
        starts.append((x, y, h, curv))
        lengths.append(length)
        kinds.append(kind)
        if curv == 0.0:
            x += length * math.cos(h)
            y += length * math.sin(h)
        else:
            r = 1.0 / curv
            x += r * (math.sin(h + curv * length) - math.sin(h))
            y -= r * (math.cos(h + curv * length) - math.cos(h))
            h += curv * length
    total = float(sum(lengths))
    n = int(math.floor(total / spacing_m + 1e-9)) + 1
    s = np.arange(n) * spacing_m
    if total - s[-1] > 1e-9:
        s = np.append(s, total)
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    idx = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, len(lengths) - 1)
    xy = np.empty((len(s), 2))
    heading = np.empty(len(s))
    curvature = np.empty(len(s))
    for i, (x0, y0, h0, c) in enumerate(starts):
        m = idx == i
        u = s[m] - edges[i]
        if c == 0.0:
            xy[m, 0] = x0 + u * math.cos(h0)
            xy[m, 1] = y0 + u * math.sin(h0)
        else:
            r = 1.0 / c
            xy[m, 0] = x0 + r * (np.sin(h0 + c * u) - math.sin(h0))
            xy[m, 1] = y0 - r * (np.cos(h0 + c * u) - math.cos(h0))
        heading[m] = h0 + c * u
        curvature[m] = c
    return ReferencePath(xy=xy, heading=wrap_angle(heading), curvature=curvature, s_m=s,
                         sample_spacing_m=spacing_m)


def straight_path(length_m: float = 60.0, **kw) -> ReferencePath:
    return path_from_pieces([line(length_m)], **kw)


def circle_path(radius_m: float = 12.0, turns: float = 1.0, lead_in_m: float = 5.0, **kw) -> ReferencePath:
    return path_from_pieces([line(lead_in_m), arc(radius_m, 2 * math.pi * turns)], **kw)


def s_curve_path(radius_m: float = 10.0, angle_rad: float = math.pi / 2, straight_m: float = 10.0, **kw) -> ReferencePath:
    return path_from_pieces([line(straight_m), arc(radius_m, angle_rad), arc(radius_m, -angle_rad),
                             line(straight_m)], **kw)


def u_turn_path(radius_m: float = 6.0, straight_m: float = 15.0, **kw) -> ReferencePath:
    return path_from_pieces([line(straight_m), arc(radius_m, math.pi), line(straight_m)], **kw)


def campus_like_path(**kw) -> ReferencePath:
    """A street-grid route: straights joined by 90-degree corners of 6 m radius, both ways."""
    q = math.pi / 2
    return path_from_pieces([line(40), arc(6, q), line(30), arc(6, -q), line(50), arc(6, -q), line(25),
                             arc(6, q), line(35), arc(8, q), line(20)], **kw)
