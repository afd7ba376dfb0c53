"""Sensor footprints as point sets in the car frame (x forward, y left, origin at the rear axle).

Computed once from the scenario; every tick they are rotated and translated
with the true pose and the grid is read at all of them at once
(:class:`cosim.navigation.grid_sensors.GridSampler`). Each footprint covers its
region exactly: the last row of the camera lies on its range, the edges on its
half-width, so a user-set range (e.g. a 30 m camera) is what the car sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.scenario import CameraConfig, LidarConfig, VehicleConfig


@dataclass(frozen=True)
class CarGeometry:
    """Lengths of the car that place the sensors: front = rear axle + wheelbase + front overhang."""

    wheelbase_m: float = 2.2
    rear_overhang_m: float = 0.566
    front_overhang_m: float = 0.566
    width_m: float = 1.508

    @property
    def front_offset_m(self) -> float:
        """Distance from the rear axle (the pose's reference point) to the front-centre point."""
        return self.wheelbase_m + self.front_overhang_m

    @classmethod
    def from_vehicle(cls, v: VehicleConfig) -> "CarGeometry":
        return cls(v.wheelbase_m, v.rear_overhang_m, v.front_overhang_m, v.width_m)


def _even_steps(length_m: float, spacing_m: float) -> np.ndarray:
    """0 .. length inclusive in equal steps no longer than ``spacing_m``."""
    n = max(1, int(math.ceil(length_m / spacing_m - 1e-9)))
    return np.linspace(0.0, length_m, n + 1)


def camera_points(cfg: CameraConfig, car: CarGeometry) -> np.ndarray:
    """(N, 2) rectangle from the car's front to ``range_m`` ahead, ``width_m`` wide, centred.

    Rows run from the front (x = front offset) to exactly front + range; columns
    from -width/2 to +width/2, both at most ``spacing_m`` apart (the seed:
    17 x 48 points, 0.1763 m x 0.17 m). Ordered row by row from the nearest.
    """
    xs = car.front_offset_m + _even_steps(cfg.range_m, cfg.spacing_m)
    ys = _even_steps(cfg.width_m, cfg.spacing_m) - 0.5 * cfg.width_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=-1)


def lidar_points(cfg: LidarConfig, car: CarGeometry, spacing_m: float) -> np.ndarray:
    """(N, 2) trapezoid ahead of the front: min_range..range, width near_width -> far_width, plus the front point.

    The seed's lidar (0.25 m rows, 0.1 m across, +-0.4 .. +-2.4 m) is this with
    its spacing; here rows and columns are ``spacing_m`` apart (the grid's
    resolution by default) so a distance is good to one cell.
    """
    if cfg.range_m <= cfg.min_range_m:
        raise ValueError(f"sensors.lidar: range_m ({cfg.range_m}) must exceed min_range_m ({cfg.min_range_m})")
    depth = cfg.range_m - cfg.min_range_m
    pts = [(car.front_offset_m, 0.0)]
    for dx in _even_steps(depth, spacing_m):
        half = 0.5 * (cfg.near_width_m + (cfg.far_width_m - cfg.near_width_m) * dx / depth)
        for y in _even_steps(2.0 * half, spacing_m) - half:
            pts.append((car.front_offset_m + cfg.min_range_m + dx, y))
    return np.asarray(pts, dtype=float)


def body_points(car: CarGeometry, margin_m: float, spacing_m: float) -> np.ndarray:
    """(N, 2) the car's box (rear overhang .. front, full body width) grown by ``margin_m``, filled.

    The proximity sensor: the seed sampled only the outline of a box 1.28 m wide
    (the wheel track); a filled box of the body width also catches an object
    that a fast car jumps over between ticks.
    """
    x0, x1 = -car.rear_overhang_m - margin_m, car.front_offset_m + margin_m
    half = 0.5 * car.width_m + margin_m
    xs = x0 + _even_steps(x1 - x0, spacing_m)
    ys = _even_steps(2.0 * half, spacing_m) - half
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=-1)
