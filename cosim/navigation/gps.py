"""GPS receiver model: noise, rate, latency and breakups (map zones, scenario polygons, random ones).

Pure apart from its seeded generators. A fix is measured at the true
position plus N(0, sigma^2) per axis on the receiver's own clock (rate
1-10 Hz) and delivered ``latency`` later; no fix is measured while the car
is in a breakup.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid

_BREAKUP = int(Code.GPS_BREAKUP)


def points_in_polygon(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of the points (N, 2) lie inside the polygon (M, 2)."""
    xy = np.atleast_2d(np.asarray(xy, float))
    poly = np.asarray(polygon, float)
    x, y = xy[:, 0:1], xy[:, 1:2]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return ((crosses & (x < x_at)).sum(axis=1) % 2) == 1


class BreakupZones:
    """Where the GPS has no fix: cells of code 6, zones of code 6 and extra world polygons."""

    def __init__(self, grid: OccupancyGrid, polygons_xy_m: list[list[tuple[float, float]]] = ()):
        self.grid = grid
        self.polygons = [np.asarray(p, float) for p in polygons_xy_m]
        for i, p in enumerate(self.polygons):
            if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
                raise ValueError(f"events.gps_breakup_zones[{i}]: a polygon needs at least 3 [x, y] points")
        self._boxes = [(p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()) for p in self.polygons]
        self._zone_is_breakup = np.zeros(1, dtype=bool)
        if grid.zones:
            self._zone_is_breakup = np.zeros(max(z.index for z in grid.zones) + 1, dtype=bool)
            for z in grid.zones:
                self._zone_is_breakup[z.index] = z.code == Code.GPS_BREAKUP

    def contains(self, x: float, y: float) -> bool:
        g = self.grid
        row, col = g.world_to_cell_scalar(x, y)
        if 0 <= row < g.height and 0 <= col < g.width:
            if g.codes[row, col] == _BREAKUP:
                return True
            if g.zone_index is not None:
                zi = int(g.zone_index[row, col])
                if 0 < zi < len(self._zone_is_breakup) and self._zone_is_breakup[zi]:
                    return True
        for (x0, y0, x1, y1), p in zip(self._boxes, self.polygons):
            if x0 <= x <= x1 and y0 <= y <= y1 and points_in_polygon(np.array([[x, y]]), p)[0]:
                return True
        return False


@dataclass
class GpsFix:
    """A delivered fix: position and the time it was measured (earlier than delivery under latency)."""

    xy: np.ndarray
    measured_time_s: float


class GpsReceiver:
    """Noise, rate, latency and breakups of one GPS receiver (one tick = ``dt_s``)."""

    def __init__(self, sigma_m: float, rate_hz: float, latency_s: float, dt_s: float, zones: BreakupZones,
                 random_probability: float, random_duration_s: float,
                 noise_rng: np.random.Generator, breakup_rng: np.random.Generator):
        if not 0 < rate_hz:
            raise ValueError(f"sensors.gps_rate_hz must be > 0, got {rate_hz}")
        self.sigma_m = sigma_m
        self.rate_hz = rate_hz
        self.dt_s = dt_s
        self.latency_ticks = int(round(latency_s / dt_s))
        self.zones = zones
        self.random_probability = random_probability
        self.random_ticks = max(1, int(round(random_duration_s / dt_s)))
        self._noise = noise_rng
        self._breakup = breakup_rng
        self._random_left = 0
        self._pending: deque[tuple[int, GpsFix]] = deque()
        self.in_breakup = False

    def _measures_at(self, tick: int) -> bool:
        """The receiver's own clock: a fix whenever floor(t * rate) advances (exact mean rate)."""
        if tick == 0:
            return True
        k = self.dt_s * self.rate_hz
        return math.floor(tick * k + 1e-9) != math.floor((tick - 1) * k + 1e-9)

    def step(self, tick: int, x: float, y: float) -> GpsFix | None:
        """Advance one tick at true position (x, y); the fix delivered this tick, if any."""
        noise = self._noise.normal(0.0, 1.0, 2) * self.sigma_m   # drawn every tick: streams stay aligned
        u = self._breakup.random()
        if self._random_left > 0:           # inside a random breakup that started earlier
            self._random_left -= 1
            random_now = True
        elif self.random_probability > 0 and u < self.random_probability:
            self._random_left = self.random_ticks - 1
            random_now = True
        else:
            random_now = False
        self.in_breakup = random_now or self.zones.contains(x, y)
        if not self.in_breakup and self._measures_at(tick):
            fix = GpsFix(np.array([x, y]) + noise, tick * self.dt_s)
            self._pending.append((tick + self.latency_ticks, fix))
        if self._pending and self._pending[0][0] <= tick:
            return self._pending.popleft()[1]
        return None
