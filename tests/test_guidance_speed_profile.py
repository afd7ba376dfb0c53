"""The speed profile's acceleration and braking passes, and what a lanes-mode plan loads.

The passes skip the samples no cap touches; they must give the plain loop's result bit for bit, and the
braking distance of the profile must be v^2 / (2 a).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.guidance.metrics import _limit_accel, speed_profile

ROOT = Path(__file__).resolve().parent.parent


def _plain_loop(v: np.ndarray, ds: np.ndarray, a: float) -> None:
    """The definition: forward then backward, every sample in order."""
    two_a_ds = 2.0 * a * ds
    for i in range(1, len(v)):
        cap = math.sqrt(v[i - 1] * v[i - 1] + two_a_ds[i - 1])
        if v[i] > cap:
            v[i] = cap
    for i in range(len(v) - 2, -1, -1):
        cap = math.sqrt(v[i + 1] * v[i + 1] + two_a_ds[i])
        if v[i] > cap:
            v[i] = cap


@pytest.mark.parametrize("seed", range(4))
def test_passes_equal_the_plain_loop_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    for trial in range(300):
        n = int(rng.integers(1, 300))
        v = rng.uniform(0.0, 12.0, n)
        if trial % 3 == 0:  # stops inside the profile
            v[rng.integers(0, n, size=max(1, n // 20))] = 0.0
        if trial % 5 == 0:  # plateaus: equal neighbours
            v = np.round(v, 1)
        ds = rng.uniform(0.01, 0.3, max(n - 1, 0))
        a = float(rng.uniform(0.3, 3.0))
        want, got = v.copy(), v.copy()
        _plain_loop(want, ds, a)
        _limit_accel(got, ds, a)
        assert np.array_equal(want.view(np.int64), got.view(np.int64)), (seed, trial)


def test_profile_brakes_over_v_squared_over_two_a():
    s = np.linspace(0.0, 400.0, 8001)  # 0.05 m samples
    v, stops = speed_profile(s, np.zeros_like(s), np.ones(len(s), dtype=np.uint8), max_speed_mps=10.0,
                             max_accel_mps2=1.25)
    assert stops == 0
    assert v[0] == 0.0 and v[-1] == 0.0 and v.max() == 10.0
    full = np.flatnonzero(v == 10.0)
    braking_m = s[-1] - s[full[-1]]
    accel_m = s[full[0]] - s[0]
    assert braking_m == pytest.approx(10.0 ** 2 / (2 * 1.25), abs=0.05)
    assert accel_m == pytest.approx(10.0 ** 2 / (2 * 1.25), abs=0.05)


PLAN = r"""
import json, sys
import numpy as np
from pathlib import Path
from cosim.guidance import plan_route
from cosim.scenario import load_scenario, resolve_map_dir, resolve_net_file
from cosim.world.grid import OccupancyGrid
from cosim.world.lane_network import load_lane_network

f = Path("scenarios/campus_lights_stops.toml").resolve()
sc = load_scenario(f)
grid = OccupancyGrid.load(resolve_map_dir(sc, f.parent))
lanes = load_lane_network(resolve_net_file(sc, f.parent))
res = plan_route(grid, np.asarray(sc.route.checkpoints, float), sc.route.start_heading_rad,
                 sc.route.end_heading_rad, sc.planner, sc.vehicle, lanes=lanes)
print(json.dumps({"mode": res.mode, "on_road": res.metrics.on_road, "distance_m": res.metrics.distance_m,
                  "loaded": sorted(m for m in ("numba", "scipy.ndimage", "scipy.stats") if m in sys.modules)}))
"""


def test_a_lanes_plan_loads_neither_numba_nor_ndimage():
    """The guidance node of a lanes-mode run stays small: the grid modes' numba search is not imported."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", PLAN], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["mode"] == "lanes" and got["on_road"] and got["distance_m"] > 50.0, got
    assert got["loaded"] == [], got
