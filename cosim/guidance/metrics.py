"""Predicted path figures (the seed's Table XI) and the speed profile they come from."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cosim.world.grid import OccupancyGrid

#: lateral acceleration the predicted speed profile allows in curves (m/s^2)
LATERAL_ACCEL_MPS2 = 2.0
#: the seed's restart floor of the simulated velocity (1 = map maximum)
V_HAT_FLOOR = 0.05
#: heading windows of the seed's orientation statistics (G10 step 8)
START_WINDOW_M = 1.0
END_WINDOW_M = 2.0
#: time the seed's car stands at a stop sign (30 steps of 0.1 s)
STOP_WAIT_S = 3.0
#: stop-zone cells closer than this along the path belong to the same stop (m)
STOP_ZONE_GAP_M = 10.0


@dataclass
class PlanMetrics:
    """What `cosim plan` prints. ``to_json`` gives exactly DESIGN's plan keys."""

    distance_m: float
    predicted_duration_s: float
    mean_velocity_kmh: float
    speed_kmh: float
    initial_orientation_error_deg: float
    final_orientation_error_deg: float
    plan_time_s: float
    n_samples: int
    sample_spacing_m: float
    checkpoints_skipped: list[int] = field(default_factory=list)
    on_road: bool = True

    def to_json(self) -> dict:
        return {
            "distance_m": float(self.distance_m),
            "predicted_duration_s": float(self.predicted_duration_s),
            "mean_velocity_kmh": float(self.mean_velocity_kmh),
            "speed_kmh": float(self.speed_kmh),
            "initial_orientation_error_deg": float(self.initial_orientation_error_deg),
            "final_orientation_error_deg": float(self.final_orientation_error_deg),
            "plan_time_s": float(self.plan_time_s),
            "n_samples": int(self.n_samples),
            "sample_spacing_m": float(self.sample_spacing_m),
            "checkpoints_skipped": [int(i) for i in self.checkpoints_skipped],
            "on_road": bool(self.on_road),
        }


def orientation_errors_deg(xy: np.ndarray, s_m: np.ndarray, start_heading_rad: float,
                           end_heading_rad: float) -> tuple[float, float]:
    """Seed G10 step 8: |median heading - request| over the first 1 m and the last 2 m, in degrees.

    Headings are those of consecutive samples (the seed's ``theta_generator``);
    the median is taken of the wrapped differences, so it is safe across +-pi.
    """
    if len(xy) < 2:
        return 0.0, 0.0
    d = np.diff(xy, axis=0)
    seg = np.arctan2(d[:, 1], d[:, 0])
    heading = np.append(seg, seg[-1])
    first = s_m <= s_m[0] + START_WINDOW_M
    last = s_m >= s_m[-1] - END_WINDOW_M
    first[0] = last[-2] = True
    e0 = np.median(np.angle(np.exp(1j * (heading[first] - start_heading_rad))))
    e1 = np.median(np.angle(np.exp(1j * (heading[last] - end_heading_rad))))
    return abs(math.degrees(e0)), abs(math.degrees(e1))


def speed_profile(s_m: np.ndarray, curvature: np.ndarray, codes: np.ndarray, max_speed_mps: float,
                  max_accel_mps2: float, limits_mps: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Predicted speed (m/s) per sample and the number of stops.

    Limits: the map maximum; the curve limit ``sqrt(a_lat/|kappa|)``; the
    per-sample ``limits_mps`` (speed-limit zones); the
    seed's 0.9 weight in traffic-light zones; a stop at the entry of each
    stop-sign zone (code 4); acceleration and braking at ``max_accel_mps2``,
    from rest at the start and to rest at the goal.
    """
    v = np.full(len(s_m), max_speed_mps)
    v = np.minimum(v, np.sqrt(LATERAL_ACCEL_MPS2 / np.maximum(np.abs(curvature), 1e-9)))
    if limits_mps is not None:
        v = np.minimum(v, limits_mps)
    v = np.where(codes == 3, v * 0.9, v)
    v = np.maximum(v, V_HAT_FLOOR * max_speed_mps)
    stop = codes == 4
    entries = np.nonzero(stop & ~np.concatenate([[False], stop[:-1]]))[0]
    # a ragged zone edge re-enters the zone: one stop per zone, not per entry
    s_stop = s_m[stop]
    entries = np.array([i for i in entries
                        if not np.any((s_stop < s_m[i]) & (s_stop >= s_m[i] - STOP_ZONE_GAP_M))], dtype=int)
    v[entries] = 0.0
    ds = np.diff(s_m)
    v[0] = 0.0
    v[-1] = 0.0
    _limit_accel(v, ds, max_accel_mps2)
    return v, int(len(entries))


def _limit_accel(v: np.ndarray, ds: np.ndarray, a: float) -> None:
    """In place: forward (acceleration) and backward (braking) passes of v^2 <= v_prev^2 + 2 a ds."""
    two_a_ds = 2.0 * a * ds
    _cap_forward(v, two_a_ds)
    _cap_forward(v[::-1], two_a_ds[::-1])


def _cap_forward(v: np.ndarray, two_a_ds: np.ndarray) -> None:
    """In place, in order i = 1, 2, ...: ``v[i] = min(v[i], sqrt(v[i-1]^2 + two_a_ds[i-1]))``.

    The same floating-point operations as the plain loop, so the same bits, but the loop runs only over
    the samples a cap changes (the ramps): a sample can change only where the cap of the original
    values bites, or right after a sample that changed.
    """
    if len(v) < 2:
        return
    bites = np.flatnonzero(v[1:] > np.sqrt(v[:-1] * v[:-1] + two_a_ds)) + 1
    sqrt = math.sqrt
    n = len(v)
    done = 0  # samples below this index are final
    for start in bites.tolist():
        if start < done:
            continue
        i = start
        prev = float(v[i - 1])
        while i < n:
            cap = sqrt(prev * prev + float(two_a_ds[i - 1]))
            if not v[i] > cap:
                break
            v[i] = cap
            prev = cap
            i += 1
        done = i + 1


def zone_speed_limits_mps(grid: OccupancyGrid, xy: np.ndarray) -> np.ndarray | None:
    """Per sample, the speed limit of the speed-limit zone it is in (m/s, inf outside), from the grid's zones."""
    limits = {z.index: z.speed_limit_kmh / 3.6 for z in grid.zones
              if z.code == 7 and z.speed_limit_kmh is not None}
    if not limits or grid.zone_index is None:
        return None
    idx = grid.zone_at(xy)
    out = np.full(len(xy), np.inf)
    for k, v in limits.items():
        out[idx == k] = v
    return out


def duration_s(s_m: np.ndarray, v_mps: np.ndarray, n_stops: int = 0) -> float:
    """Time along the samples (mean speed per segment) plus the waits at stop signs."""
    ds = np.diff(s_m)
    vm = np.maximum(0.5 * (v_mps[:-1] + v_mps[1:]), 1e-3)
    return float(np.sum(ds / vm)) + STOP_WAIT_S * n_stops
