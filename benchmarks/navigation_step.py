"""Microseconds per tick of the navigation part, against naive baselines run in the same process.

    .venv/bin/python benchmarks/navigation_step.py [--ticks N] [--accuracy]

Rows:
- EKF predict + update: the unrolled EKF (what filter="ekf" runs) vs filterpy's
  ExtendedKalmanFilter used as documented (F, Q, predict, update with
  HJacobian/Hx/residual), and filterpy's UKF;
- grid sampling of the camera footprint: precomputed car-frame offsets gathered in
  one compiled pass (GridSampler, what the sensors run) vs naive numpy (rotation matrix, world
  points, OccupancyGrid.lookup) vs ``cv2.warpAffine`` nearest;
- the whole tick: SensorSuite.measure + Estimator.step on a 160 m x 160 m grid
  at 0.1 m with a light, a crosswalk, a person and another vehicle in view.
With --accuracy, also the RMS position error of raw GPS, the EKF and the UKF on
the seed's Z path (normal and high noise) and the EKF's mean NEES.
The seed spent 114 ms per tick (mostly plotting); its sensors alone were
per-point MATLAB loops.
"""

from __future__ import annotations

import argparse
import math
import time

import cv2
import numpy as np

from cosim.navigation import SensorSuite, make_estimator
from cosim.navigation.filterpy_cores import FilterpyEKF, FilterpyUKF
from cosim.navigation.filters import FastEKF
from cosim.navigation.footprints import CarGeometry, camera_points
from cosim.navigation.grid_sensors import GridSampler
from cosim.scenario import scenario_from_dict
from cosim.world.codes import Code
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.state import TrafficSnapshot, VehicleState


def per_call_us(fn, n: int, repeats: int = 5) -> float:
    """Best-of-``repeats`` mean time of ``fn(i)`` over ``n`` calls, in microseconds."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(n):
            fn(i)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def make_world():
    res, half = 0.1, 80.0
    n = int(2 * half / res)
    codes = np.ones((n, n), np.uint8)
    codes[:, :50] = Code.OFF_ROAD
    zone_index = np.zeros((n, n), np.uint16)
    grid = OccupancyGrid(codes=codes, resolution_m=res, origin_xy_m=(-half, half), zone_index=zone_index,
                         zones=[Zone(1, Code.TRAFFIC_LIGHT), Zone(2, Code.CROSSWALK)])
    rc = grid.world_to_cell(np.array([[5.0, 2.0], [6.0, -2.0]]))
    grid.codes[rc[0, 0]:rc[1, 0], rc[0, 1]:rc[1, 1]] = Code.TRAFFIC_LIGHT
    grid.zone_index[rc[0, 0]:rc[1, 0], rc[0, 1]:rc[1, 1]] = 1
    rc = grid.world_to_cell(np.array([[4.0, 3.0], [4.8, -3.0]]))
    grid.codes[rc[0, 0]:rc[1, 0], rc[0, 1]:rc[1, 1]] = Code.CROSSWALK
    grid.zone_index[rc[0, 0]:rc[1, 0], rc[0, 1]:rc[1, 1]] = 2
    snap = TrafficSnapshot(light_states={1: "r"}, persons_xy=np.array([[4.5, 1.5]]), person_ids=("p0",),
                           vehicle_ids=("v0",),
                           vehicle_footprints=np.array([[[4.0, -3.5], [8.0, -3.5], [8.0, -1.8], [4.0, -1.8]]]))
    return grid, snap


def bench_filters(n: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    steps = [(0.3 + 0.01 * rng.standard_normal(), 0.01 * rng.standard_normal(),
              (0.3 * i + 0.1 * rng.standard_normal(), 0.1 * rng.standard_normal(), 0.01 * rng.standard_normal()))
             for i in range(n)]
    P0 = np.diag([0.01, 0.01, 1e-4])
    out = {}
    for name, cls in (("ekf_fast", FastEKF), ("ekf_filterpy", FilterpyEKF), ("ukf_filterpy", FilterpyUKF)):
        core = cls(np.zeros(3), P0)

        def tick(i, core=core):
            nm, dth, z = steps[i]
            core.predict(nm, dth, 2.5e-4, 1e-6)
            core.update_pose(z, 0.01, 0.01, 1e-4, 1e9)
        out[name] = per_call_us(tick, n)
    return out


def bench_sampling(n: int, grid: OccupancyGrid) -> dict[str, float]:
    sc = scenario_from_dict({})
    car = CarGeometry.from_vehicle(sc.vehicle)
    pts = camera_points(sc.sensors.camera, car)
    sampler = GridSampler(grid, {"camera": pts})
    poses = [(0.3 * i % 50.0, 0.1 * (i % 7), 0.01 * i) for i in range(n)]

    def naive(i):
        x, y, th = poses[i]
        c, s = math.cos(th), math.sin(th)
        world = pts @ np.array([[c, s], [-s, c]]) + (x, y)
        return grid.lookup(world)

    def gather(i):
        return sampler.sample(*poses[i])[0]

    cam = sc.sensors.camera
    n_fwd = len(np.unique(pts[:, 0]))
    n_lat = len(np.unique(pts[:, 1]))
    dx, dy = cam.range_m / (n_fwd - 1), cam.width_m / (n_lat - 1)
    ox, oy = grid.origin_xy_m
    res = grid.resolution_m
    out_img = np.empty((n_fwd, n_lat), np.uint8)

    def warp(i):
        x, y, th = poses[i]
        c, s = math.cos(th), math.sin(th)
        fx, fy = car.front_offset_m, -0.5 * cam.width_m
        # output (u = lateral index, v = forward index) -> source (col, row)
        M = np.array([[-s * dy / res, c * dx / res, (x + c * fx - s * fy - ox) / res],
                      [-c * dy / res, -s * dx / res, (oy - (y + s * fx + c * fy)) / res]])
        return cv2.warpAffine(grid.codes, M, (n_lat, n_fwd), dst=out_img,
                              flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=0)

    agree = np.mean([np.array_equal(naive(i), gather(i)) for i in range(50)])
    return {"points": len(pts), "naive_numpy": per_call_us(naive, n), "gather": per_call_us(gather, n),
            "warp_affine": per_call_us(warp, n), "gather_equals_naive": agree}


def bench_tick(n: int, grid: OccupancyGrid, snap: TrafficSnapshot, camera_range_m: float) -> dict[str, float]:
    sc = scenario_from_dict({"sensors": {"camera": {"range_m": camera_range_m}}})
    suite = SensorSuite(grid, sc)
    est = make_estimator(sc, (0.0, 0.0, 0.0))
    states = [VehicleState(0.05 * (i % 20), 0.0, 0.001 * (i % 20), v=0.5, energy_J=1e6) for i in range(n)]
    readings = []

    def sense(i):
        readings.append(suite.measure(i, states[i], snap))
    t_sense = per_call_us(sense, n, repeats=3)
    r = readings[-1]
    t_est = per_call_us(lambda i: est.step(readings[i]), n, repeats=3)
    ref = make_estimator(sc, (0.0, 0.0, 0.0), filter="ekf_filterpy")
    t_ref = per_call_us(lambda i: ref.step(readings[i]), n, repeats=3)
    return {"points": len(suite.sampler.points_car), "sensors": t_sense, "estimator": t_est, "estimator_ref": t_ref,
            "flags": (r.flags.red_light, r.flags.crosswalk, r.flags.person, round(r.flags.obstacle_distance_m, 2))}


def accuracy(runs: int = 20) -> None:
    """Position error on the seed's Z path (400 ticks at 3 m/s), mean over seeded runs."""
    from cosim.navigation.synthetic import drive, open_grid
    from cosim.world.state import wrap_angle

    truth = drive(400)
    high = dict(gps_sigma_m=1.0, compass_sigma_rad=0.05, odometry_drift_m=0.02, visual_odometry_sigma_rad=0.005)
    print(f"\n{'estimation error on the Z path, ' + str(runs) + ' seeds':44s} {'gps sigma':>9s} {'raw GPS':>8s} "
          f"{'ekf':>8s} {'ukf':>8s} {'NEES':>6s}  (RMS position error, m; NEES of ekf, 3 = ideal)")
    for label, noise in (("normal noise (seed sigmas)", {}), ("high noise", high)):
        err = {"gps": [], "ekf": [], "ukf": []}
        nees = []
        for seed in range(runs):
            sc = scenario_from_dict({"simulation": {"seed": seed}, "sensors": noise})
            for filt in ("ekf", "ukf"):
                suite = SensorSuite(open_grid(), sc)
                est = make_estimator(sc, tuple(truth[0, :3]), filter=filt)
                e2, g2 = [], []
                for k, (x, y, th, v) in enumerate(truth):
                    r = suite.measure(k, VehicleState(x, y, th, v=v, energy_J=1e6), TrafficSnapshot())
                    e = est.step(r)
                    e2.append((e.x - x) ** 2 + (e.y - y) ** 2)
                    if r.gps_xy is not None:
                        g2.append((r.gps_xy[0] - x) ** 2 + (r.gps_xy[1] - y) ** 2)
                    if filt == "ekf":
                        d = np.array([e.x - x, e.y - y, wrap_angle(e.theta - th)])
                        nees.append(float(d @ np.linalg.solve(e.covariance, d)))
                err[filt].append(np.mean(e2))
                if filt == "ekf":
                    err["gps"].append(np.mean(g2))
        rms = {k: math.sqrt(np.mean(v)) for k, v in err.items()}
        sigma = scenario_from_dict({"sensors": noise}).sensors.gps_sigma_m
        print(f"{label:44s} {sigma:9.2f} {rms['gps']:8.3f} {rms['ekf']:8.3f} {rms['ukf']:8.3f} {np.mean(nees):6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--accuracy", action="store_true", help="also print the estimation error on the Z path")
    args = ap.parse_args()
    n = args.ticks
    grid, snap = make_world()
    f = bench_filters(n)
    s = bench_sampling(n, grid)
    print(f"{'navigation, per tick':52s} {'us':>9s} {'vs baseline':>12s}")
    print(f"{'EKF predict+update, filterpy EKF (baseline)':52s} {f['ekf_filterpy']:9.1f} {1.0:11.2f}x")
    print(f"{'EKF predict+update, unrolled (filter=ekf)':52s} {f['ekf_fast']:9.1f} "
          f"{f['ekf_filterpy'] / f['ekf_fast']:11.2f}x")
    print(f"{'UKF predict+update, filterpy (filter=ukf)':52s} {f['ukf_filterpy']:9.1f} "
          f"{f['ekf_filterpy'] / f['ukf_filterpy']:11.2f}x")
    label = f"camera {s['points']} pts, naive numpy lookup (baseline)"
    print(f"{label:52s} {s['naive_numpy']:9.1f} {1.0:11.2f}x")
    print(f"{'camera, precomputed offsets, compiled gather (used)':52s} {s['gather']:9.1f} "
          f"{s['naive_numpy'] / s['gather']:11.2f}x")
    print(f"{'camera, cv2.warpAffine nearest':52s} {s['warp_affine']:9.1f} "
          f"{s['naive_numpy'] / s['warp_affine']:11.2f}x")
    print(f"(the gather reads the same cells as the naive lookup in {s['gather_equals_naive']:.0%} of poses)")
    for rng_m in (3.0, 30.0):
        t = bench_tick(max(200, n // 4), grid, snap, rng_m)
        label = f"SensorSuite.measure, {rng_m:g} m camera ({t['points']} pts)"
        print(f"{label:52s} {t['sensors']:9.1f}")
        print(f"{'Estimator.step (ekf_filterpy, baseline)':52s} {t['estimator_ref']:9.1f} {1.0:11.2f}x")
        print(f"{'Estimator.step (ekf)':52s} {t['estimator']:9.1f} {t['estimator_ref'] / t['estimator']:11.2f}x")
        total = t["sensors"] + t["estimator"]
        print(f"{'sensors + estimator, whole tick':52s} {total:9.1f} {114e3 / total:11.0f}x vs the seed's 114 ms")
        print(f"  flags seen (red_light, crosswalk, person, obstacle m): {t['flags']}")
    if args.accuracy:
        accuracy()


if __name__ == "__main__":
    main()
