"""Synthetic drives for checking the estimator: the seed's Z-shaped path and a kinematic car following it.

The truth is the seed's kinematic car (C1, explicit Euler: the position moves
along the heading of the start of the step) steered by pure pursuit, so the
sensors and filters can be measured against a known trajectory without SUMO
or an FMU. Used by the tests and by ``benchmarks/navigation_step.py``.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.grid import OccupancyGrid
from cosim.world.polyline import arc_length
from cosim.world.state import ReferencePath, wrap_angle

#: Corners of the seed's Z-shaped test path (world metres): two legs east joined by a diagonal.
Z_CORNERS = np.array([[0.0, 0.0], [40.0, 0.0], [5.0, -30.0], [45.0, -30.0]])


def polyline_samples(corners: np.ndarray = Z_CORNERS, spacing_m: float = 0.05) -> np.ndarray:
    """(N, 2) points every ``spacing_m`` along the polyline through ``corners`` (last corner included)."""
    corners = np.asarray(corners, float)
    pts = []
    for a, b in zip(corners[:-1], corners[1:]):
        n = max(1, int(np.linalg.norm(b - a) / spacing_m))
        pts.append(a + (b - a) * np.linspace(0.0, 1.0, n, endpoint=False)[:, None])
    pts.append(corners[-1:])
    return np.concatenate(pts)


def reference_path(corners: np.ndarray = Z_CORNERS, spacing_m: float = 0.05) -> ReferencePath:
    """The polyline as a ReferencePath (headings of consecutive samples, zero curvature)."""
    xy = polyline_samples(corners, spacing_m)
    d = np.diff(xy, axis=0)
    heading = np.r_[np.arctan2(d[:, 1], d[:, 0]), math.atan2(d[-1, 1], d[-1, 0])]
    s = arc_length(xy)
    return ReferencePath(xy=xy, heading=heading, curvature=np.zeros(len(xy)), s_m=s, sample_spacing_m=spacing_m)


def drive(n_ticks: int = 400, corners: np.ndarray = Z_CORNERS, speed_mps: float = 3.0, dt_s: float = 0.1,
          wheelbase_m: float = 2.2, lookahead_m: float = 4.0, max_steer_rad: float = math.pi / 4) -> np.ndarray:
    """(n_ticks, 4) true x, y, theta, v of a kinematic car following the polyline at constant speed."""
    path = polyline_samples(corners)
    x, y = float(path[0, 0]), float(path[0, 1])
    j = min(len(path) - 1, 20)                  # the heading of the first metre (paths may start with a wiggle)
    th = math.atan2(path[j, 1] - y, path[j, 0] - x)
    k = 0
    w_max = speed_mps * math.tan(max_steer_rad) / wheelbase_m
    ahead = int(lookahead_m / 0.05)
    out = np.empty((n_ticks, 4))
    for i in range(n_ticks):
        out[i] = (x, y, th, speed_mps)
        win = path[k:k + 200]
        k += int(np.argmin(np.hypot(win[:, 0] - x, win[:, 1] - y)))
        tx, ty = path[min(len(path) - 1, k + ahead)]
        alpha = wrap_angle(math.atan2(ty - y, tx - x) - th)
        if abs(alpha) > math.pi / 2:            # target behind: turn as hard as the car can
            omega = math.copysign(w_max, alpha)
        else:
            omega = max(-w_max, min(w_max, speed_mps * 2.0 * math.sin(alpha) / lookahead_m))
        x += speed_mps * math.cos(th) * dt_s
        y += speed_mps * math.sin(th) * dt_s
        th = wrap_angle(th + omega * dt_s)
    return out


def open_grid(center_xy=(20.0, -15.0), half_size_m: float = 60.0, resolution_m: float = 2.0) -> OccupancyGrid:
    """All road around ``center_xy`` (no marks): for estimator runs that need no grid features."""
    n = int(round(2 * half_size_m / resolution_m))
    return OccupancyGrid(codes=np.ones((n, n), np.uint8), resolution_m=resolution_m,
                         origin_xy_m=(center_xy[0] - half_size_m, center_xy[1] + half_size_m))
