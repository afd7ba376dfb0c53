"""Navigation on the seed's IST_campus map (read in place from ../shared): its stored route, its breakup zones."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import scipy.io

from cosim.navigation import SensorSuite, make_estimator
from cosim.navigation.synthetic import drive
from cosim.scenario import scenario_from_dict
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid
from cosim.world.state import TrafficSnapshot, VehicleState


@pytest.fixture(scope="module")
def ist(seed_maps_dir):
    d = seed_maps_dir / "IST_campus"
    meta = json.loads((d / "meta.json").read_text())
    codes = cv2.imread(str(d / "occupancy.png"), cv2.IMREAD_UNCHANGED)
    s = meta["metres_per_pixel"]
    grid = OccupancyGrid(codes=codes, resolution_m=s, origin_xy_m=tuple(meta["grid_transform"]["cell00_world_m"]))
    px = scipy.io.loadmat(str(d / "sampled_path_0.05_meters.mat"))["sampled_path"]
    route = np.c_[(px[:, 0] - 1) * s, (codes.shape[0] - px[:, 1]) * s]        # seed pixels -> world (meta.json)
    truth = drive(1300, corners=route)                                       # 390 m at 3 m/s
    return grid, route, truth


def test_seed_route_breakups_estimate_and_sensors(ist):
    grid, route, truth = ist
    assert np.hypot(*(truth[-1, :2] - route[-1])) < 3.0                     # the drive followed the route
    sc = scenario_from_dict({"simulation": {"seed": 1}})
    suite = SensorSuite(grid, sc)
    est = make_estimator(sc, tuple(truth[0, :3]))
    lost, err, tr, crosswalk_seen, light_seen = [], [], [], [], []
    for k, (x, y, th, v) in enumerate(truth):
        r = suite.measure(k, VehicleState(x, y, th, v=v, energy_J=1e6), TrafficSnapshot())
        e = est.step(r)
        lost.append(r.flags.gps_lost)
        err.append(np.hypot(e.x - x, e.y - y))
        tr.append(np.trace(e.covariance[:2, :2]))
        crosswalk_seen.append(r.flags.crosswalk)
        light_seen.append(any(d.code == Code.TRAFFIC_LIGHT for d in r.camera))
        assert not r.flags.proximity_collision, k
    lost, err, tr = np.array(lost), np.array(err), np.array(tr)
    on_code6 = grid.lookup(truth[:, :2]) == Code.GPS_BREAKUP
    assert np.array_equal(lost, on_code6)                                    # no fix exactly over the zones
    assert lost.sum() > 100
    sigma = sc.sensors.gps_sigma_m
    assert np.sqrt(np.mean(err ** 2)) < 0.5 * sigma
    assert err[lost].max() < 3 * sigma                                       # dead reckoning through the zones
    # the covariance grows in each breakup and is back to its usual size 2 s after it
    starts = np.flatnonzero(np.diff(lost.astype(int)) == 1) + 1
    ends = np.flatnonzero(np.diff(lost.astype(int)) == -1) + 1
    for a, b in zip(starts, ends):
        assert np.all(np.diff(tr[a:b]) > 0)
        assert tr[min(b + 20, len(tr) - 1)] < 1.5 * tr[a - 1]
    assert any(crosswalk_seen) and any(light_seen)
    assert suite.collisions == 0
