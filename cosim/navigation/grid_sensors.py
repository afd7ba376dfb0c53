"""Grid sensors: camera, lidar, proximity and inherent-collision prediction on the occupancy grid.

Pure: a :class:`GridSampler` holds every footprint's points in the car
frame, pre-scaled to cells; each tick one compiled loop (:func:`_gather`)
rotates and translates them with the pose and reads codes and zones of the
cells they fall on (a dozen numpy passes over ~1700 points cost more than the
arithmetic). The evaluation functions below turn the sampled codes into
detections and flags.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cosim.navigation.readings import CameraDetection, LidarReturns  # noqa: F401 - here before readings.py
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid

#: How far (m) the car drives from the centre of the grid window the sensors hold before they read the next one.
WINDOW_SLACK_M = 40.0
#: Code used for other vehicles in the sensors' own dynamic layer (an obstacle the lidar can name).
VEHICLE_CODE = 8
#: Codes the camera reports (the seed's N5).
CAMERA_CODES = (Code.CROSSWALK, Code.TRAFFIC_LIGHT, Code.STOP_SIGN, Code.PERSON, Code.SPEED_LIMIT)
#: Codes that are solid to the lidar, the proximity sensor and collision prediction.
OBSTACLE_CODES = (Code.OFF_ROAD, Code.PERSON, VEHICLE_CODE)

#: Look-up tables code -> bool (one ``take`` instead of np.isin in the hot path; take beats fancy indexing).
CAMERA_LUT = np.zeros(256, dtype=bool)
CAMERA_LUT[list(CAMERA_CODES)] = True
SOLID_LUT = np.zeros(256, dtype=bool)
SOLID_LUT[list(OBSTACLE_CODES)] = True

#: Seed N7: thr(n) = 1.0630 - 1.0630/(11 - n) m for n = 1..10, tested on the distance of step n-1.
INHERENT_STEPS = 10
INHERENT_THRESHOLDS_M = np.array([1.0630 - 1.0630 / (11 - n) for n in range(1, INHERENT_STEPS + 1)])


@njit(cache=True)
def _gather(px, py, c, s, col_offset, row_offset, row0, col0, height, width, flat, zone_flat, has_zones,
            idx, row, col, codes, zones):
    """Cells of car-frame points (in cells) at a pose, and the codes and zones there.

    col = (c*px - s*py) + col_offset, row = (-s*px - c*py) + row_offset, floored
    (the offsets carry the +0.5 of rounding half up: cell centres at integers): the
    cell of the whole grid. ``flat`` holds the window of ``height`` x ``width`` cells
    from (row0, col0) on; a point off it reads the sentinel cell at the end of ``flat``.
    Two loops: the arithmetic one runs at full speed, the gather one waits on memory.
    """
    sentinel = height * width
    for i in range(px.shape[0]):
        ci = int(math.floor(px[i] * c - py[i] * s + col_offset))
        ri = int(math.floor(px[i] * -s - py[i] * c + row_offset))
        row[i] = ri
        col[i] = ci
        ri -= row0
        ci -= col0
        idx[i] = ri * width + ci if (0 <= ci < width and 0 <= ri < height) else sentinel
    for i in range(px.shape[0]):
        codes[i] = flat[idx[i]]
        zones[i] = zone_flat[idx[i]] if has_zones else 0


class GridSampler:
    """Reads the grid at a fixed set of car-frame points, for any pose, with one gather.

    ``point_sets`` maps a name to (N, 2) car-frame points (x forward, y left,
    rear-axle origin). Points off the grid read ``outside_code``. The sampler
    holds a window of the grid around the car (:meth:`_window_at`: every point
    in reach plus some driving), kept flat with one sentinel cell at the end, so
    off-grid points need no masking; it reads the next window when the car
    nears the edge of this one, and the whole grid only when that is no larger.
    A tiled grid is read only there. Dynamic objects are painted (``paint``)
    only into the cells the points cover this tick, never into a copy of the grid.
    """

    def __init__(self, grid: OccupancyGrid, point_sets: dict[str, np.ndarray], outside_code: int = Code.OFF_ROAD):
        self.grid = grid
        self.outside_code = int(outside_code)
        self.names = list(point_sets)
        self.slices: dict[str, slice] = {}
        start = 0
        for name in self.names:
            n = len(point_sets[name])
            self.slices[name] = slice(start, start + n)
            start += n
        self.points_car = np.concatenate([np.asarray(point_sets[n], float).reshape(-1, 2) for n in self.names])
        self._px = self.points_car[:, 0] / grid.resolution_m
        self._py = self.points_car[:, 1] / grid.resolution_m
        #: cells from the car's cell to its farthest point, and how far the car drives before a new window
        reach = int(math.ceil(float(np.hypot(self._px, self._py).max(initial=0.0)))) + 2
        self._slack_cells = max(reach, int(math.ceil(WINDOW_SLACK_M / grid.resolution_m)))
        self._half_cells = reach + self._slack_cells
        side = 2 * self._half_cells + 1
        self._whole = grid.height * grid.width <= side * side
        self._n = len(self.points_car)
        self._no_zones = np.zeros(1, dtype=np.uint16)
        self._has_zones = grid.zone_index is not None
        self._centre: tuple[int, int] | None = None
        #: windows read so far (1 when the sampler holds the whole grid)
        self.windows_read = 0
        if self._whole:
            self._load(0, grid.height, 0, grid.width)

    def _load(self, r0: int, r1: int, c0: int, c1: int) -> None:
        g = self.grid
        self._win = (r0, c0, r1 - r0, c1 - c0)
        size = (r1 - r0) * (c1 - c0)
        self._codes_win = np.asarray(g.codes[r0:r1, c0:c1])
        self._flat = np.empty(size + 1, dtype=np.uint8)
        self._flat[:size] = self._codes_win.ravel()
        self._flat[-1] = self.outside_code
        self._zone_flat = None
        if self._has_zones:
            self._zone_flat = np.zeros(size + 1, dtype=np.uint16)
            self._zone_flat[:size] = np.asarray(g.zone_index[r0:r1, c0:c1]).ravel()
        self._sentinel = size
        self.windows_read += 1

    def _window_at(self, x: float, y: float) -> None:
        """Make sure the window holds every cell the points can reach from (x, y)."""
        if self._whole:
            return
        r, c = self.grid.world_to_cell_scalar(x, y)
        if self._centre is not None and abs(r - self._centre[0]) <= self._slack_cells \
                and abs(c - self._centre[1]) <= self._slack_cells:
            return
        h = self._half_cells
        g = self.grid
        r0, r1 = min(max(0, r - h), g.height), max(0, min(g.height, r + h + 1))
        c0, c1 = min(max(0, c - h), g.width), max(0, min(g.width, c + h + 1))
        self._load(r0, max(r0, r1), c0, max(c0, c1))
        self._centre = (r, c)

    def _gather_at(self, x: float, y: float, theta: float):
        """(codes, flat indices, zones, rows, cols) of every point at the pose (fresh arrays).

        Flat indices are of the window in force (the sentinel where off the grid); rows and cols of the grid.
        """
        self._window_at(x, y)
        g = self.grid
        n = self._n
        idx, row, col = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
        codes = np.empty(n, np.uint8)
        zones = np.empty(n, np.uint16)
        zone_flat = self._zone_flat if self._zone_flat is not None else self._no_zones
        ox, oy = g.origin_xy_m
        res = g.resolution_m
        wr0, wc0, wh, ww = self._win
        _gather(self._px, self._py, math.cos(theta), math.sin(theta), (x - ox) / res + 0.5, (oy - y) / res + 0.5,
                wr0, wc0, wh, ww, self._flat, zone_flat, self._zone_flat is not None, idx, row, col, codes, zones)
        return codes, idx, zones, row, col

    def flat_indices(self, x: float, y: float, theta: float) -> np.ndarray:
        """Flat cell index of every point at pose (x, y, theta); the sentinel where off the grid."""
        return self._gather_at(x, y, theta)[1]

    def sample(self, x: float, y: float, theta: float, paint=None) -> tuple[np.ndarray, np.ndarray]:
        """(codes, flat indices) at every point for the pose.

        ``paint(window_grid) -> codes`` adds the dynamic layer: it gets an
        :class:`OccupancyGrid` of just the cells the points cover (static codes,
        its own origin) and returns that window's codes with persons and
        vehicles painted in (e.g. :func:`cosim.world.dynamic.paint_dynamic_layer`).
        """
        codes, idx, _ = self.sample_with_zones(x, y, theta, paint)
        return codes, idx

    def sample_with_zones(self, x: float, y: float, theta: float, paint=None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(codes, flat indices, zone indices) at every point: :meth:`sample` plus :meth:`zones`, in one pass."""
        codes, idx, zones, ri, ci = self._gather_at(x, y, theta)
        if paint is None:
            return codes, idx, zones
        inside = idx != self._sentinel
        if not inside.any():
            return codes, idx, zones
        g = self.grid
        rin, cin = ri[inside], ci[inside]
        r0, r1, c0, c1 = int(rin.min()), int(rin.max()) + 1, int(cin.min()), int(cin.max()) + 1
        wr0, wc0, _, _ = self._win
        window = OccupancyGrid(codes=self._codes_win[r0 - wr0:r1 - wr0, c0 - wc0:c1 - wc0],
                               resolution_m=g.resolution_m,
                               origin_xy_m=(g.origin_xy_m[0] + c0 * g.resolution_m,
                                            g.origin_xy_m[1] - r0 * g.resolution_m))
        size = (r1 - r0) * (c1 - c0)
        layer = np.empty(size + 1, dtype=np.uint8)
        layer[-1] = self.outside_code
        layer[:size] = paint(window).ravel()
        local = (ri - r0) * (c1 - c0) + (ci - c0)
        local[~inside] = size
        return np.take(layer, local), idx, zones

    def zones(self, idx: np.ndarray) -> np.ndarray:
        """Zone index (0 = none) at flat indices from :meth:`sample`."""
        if self._zone_flat is None:
            return np.zeros(len(idx), dtype=np.uint16)
        return np.take(self._zone_flat, idx)

    def world_points(self, name: str, x: float, y: float, theta: float) -> np.ndarray:
        """World positions of one point set (for plots and tests; not used in the hot path)."""
        p = self.points_car[self.slices[name]]
        c, s = np.cos(theta), np.sin(theta)
        return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=-1)


_PERSON, _LIGHT = int(Code.PERSON), int(Code.TRAFFIC_LIGHT)


def camera_detections(codes: np.ndarray, zones: np.ndarray, points_car: np.ndarray, front_offset_m: float,
                      light_of_zone) -> list[CameraDetection]:
    """One detection per (code, zone) seen, at its nearest point; persons one per code.

    ``light_of_zone(zone_index) -> letter`` gives the colour of a light zone.
    """
    seen = CAMERA_LUT.take(codes)
    if not seen.any():
        return []
    sel = np.flatnonzero(seen)
    c = codes[sel].astype(np.int64)
    z = zones[sel].astype(np.int64)
    z[c == _PERSON] = 0
    dist = points_car[sel, 0] - front_offset_m
    key = c * 65536 + z
    order = np.lexsort((dist, key))           # by key, then by distance
    key_sorted = key[order]
    first = np.flatnonzero(np.concatenate(([True], key_sorted[1:] != key_sorted[:-1])))
    out = []
    for i in order[first]:
        code, zone = int(c[i]), int(z[i])
        light = light_of_zone(zone) if code == _LIGHT else None
        out.append(CameraDetection(code, float(dist[i]), float(points_car[sel[i], 1]), zone, light))
    out.sort(key=lambda d: d.distance_m)
    return out


def lidar_returns(codes: np.ndarray, points_car: np.ndarray, front_offset_m: float) -> LidarReturns:
    """Hits on solid codes (off-road/obstacle, person, vehicle) with their distance to the front-centre point."""
    hit = SOLID_LUT.take(codes)
    if not hit.any():
        return LidarReturns()
    rel = points_car[hit] - (front_offset_m, 0.0)
    return LidarReturns(np.hypot(rel[:, 0], rel[:, 1]), codes[hit], rel)


def inherent_collision(rel_points_car: np.ndarray, speed_mps: float, dt_s: float) -> bool:
    """Seed N7: will the front-centre point, moving straight at ``speed_mps``, come within the shrinking threshold?

    ``rel_points_car`` are static objects relative to the front-centre point in
    the car frame, so the car's own motion is a shift along x. As in the seed's
    code, step n (1..10) compares the distance of step n-1 with thr(n).
    """
    if not len(rel_points_car):
        return False
    n = np.arange(INHERENT_STEPS)[:, None]
    dx = rel_points_car[None, :, 0] - n * speed_mps * dt_s
    d2 = dx * dx + rel_points_car[None, :, 1] ** 2
    return bool((d2 < (INHERENT_THRESHOLDS_M[:, None] ** 2)).any())


def moving_collision(rel_xy_car: np.ndarray, velocity_car_mps: np.ndarray, speed_mps: float, dt_s: float,
                     radius_m: float = 0.0) -> bool:
    """N7 for moving objects (persons): both the object and the car keep their velocities for 10 steps.

    ``rel_xy_car`` (K, 2): object centres relative to the front-centre point,
    car frame; ``velocity_car_mps`` (K, 2) their velocities in the car frame;
    ``radius_m`` the objects' size, taken off the distance. Same shrinking
    thresholds and step indexing as :func:`inherent_collision`.
    """
    if not len(rel_xy_car):
        return False
    n = np.arange(INHERENT_STEPS)[:, None] * dt_s
    dx = rel_xy_car[None, :, 0] + n * (velocity_car_mps[None, :, 0] - speed_mps)
    dy = rel_xy_car[None, :, 1] + n * velocity_car_mps[None, :, 1]
    d = np.hypot(dx, dy) - radius_m
    return bool((d < INHERENT_THRESHOLDS_M[:, None]).any())


def any_contact(codes: np.ndarray) -> bool:
    """Proximity: True when any sample of the grown car box lies on a solid code."""
    return bool(SOLID_LUT.take(codes).any())
