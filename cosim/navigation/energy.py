"""Energy-based speed cap (seed N4, eq. 13-16) and progress along the reference path.

The seed capped the speed at ``E / (N_total - n) / dt / P0``: the energy left
over the idle energy still needed at 1 m/s, with the steps still needed
counted as "steps at 1 m/s minus moving steps so far". Once the car had moved
for more than half of that count the denominator went to zero and then
negative, pinning the cap. Here the steps left come from the distance left
along the path, so the ratio is energy per metre left over idle energy per
metre at the reference speed: never negative, and it falls as the battery
runs down faster than the road does.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.world.state import ReferencePath


def energy_speed_cap_mps(energy_J: float, distance_left_m: float, idle_power_W: float, zone_max_mps: float,
                         reference_speed_mps: float = 1.0, min_distance_m: float = 1.0) -> float:
    """Cap = min(zone maximum, v_ref * (E / D) / (P0 / v_ref)); 0 when the battery is empty.

    ``E / D`` is the energy per metre left; ``P0 / v_ref`` the idle energy one
    metre costs at ``v_ref`` (the seed's 1 m/s). The distance is floored at
    ``min_distance_m`` so the cap stays finite at the goal.
    """
    if energy_J <= 0.0:
        return 0.0
    if idle_power_W <= 0.0 or not math.isfinite(distance_left_m):
        return float(zone_max_mps)
    d = max(float(distance_left_m), min_distance_m)
    ratio = (energy_J / d) / (idle_power_W / reference_speed_mps)
    return float(min(zone_max_mps, reference_speed_mps * ratio))


class PathProgress:
    """Monotone progress along a reference path (the nearest sample in a window ahead of the last one)."""

    def __init__(self, path: ReferencePath, window_m: float = 10.0):
        self.xy = np.asarray(path.xy, float)
        self.s_m = np.asarray(path.s_m, float)
        spacing = path.sample_spacing_m if path.sample_spacing_m > 0 else 0.05
        self.window = max(2, int(math.ceil(window_m / spacing)))
        self.index = 0

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1]) if len(self.s_m) else 0.0

    def update(self, x: float, y: float, reset: bool = False) -> float:
        """Advance to the nearest sample to (x, y) ahead (the whole path when ``reset``); distance left, m."""
        if not len(self.xy):
            return 0.0
        lo = 0 if reset else self.index
        hi = len(self.xy) if reset else min(len(self.xy), self.index + self.window)
        seg = self.xy[lo:hi]
        d2 = (seg[:, 0] - x) ** 2 + (seg[:, 1] - y) ** 2
        self.index = lo + int(np.argmin(d2))
        return self.length_m - float(self.s_m[self.index])
