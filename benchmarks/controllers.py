"""Compare the three controllers (avatar, Stanley, pure pursuit) on the same planned paths.

For each path (straight, S-curve, U-turn, the campus route planned by guidance
when maps/campus and cosim.guidance are there, else a synthetic street-grid
route) the avatar's stp is tuned first (the seed's search), then each
controller drives the kinematic car to the goal with a perfect estimate and
with a noisy one (0.05 m, 0.005 rad white noise; means over 5 seeded
realisations). Printed per run:
RMS and max cross-track error, RMS heading error, time to goal. Then the stp
tuning time on all cores against one core in the same process.

    .venv/bin/python benchmarks/controllers.py
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.control import Controller, KinematicCar, tune_stp  # noqa: E402
from cosim.control import synthetic as sy  # noqa: E402
from cosim.control.closed_loop import run_closed_loop  # noqa: E402
from cosim.scenario import Scenario  # noqa: E402
from cosim.world.state import Estimate  # noqa: E402

KINDS = ("avatar", "stanley", "pure_pursuit")
NOISE = (0.05, 0.005)   # estimate noise: m per axis, rad
NOISE_SEEDS = 5         # noisy figures are means over this many noise realisations


def campus_path():
    """The campus scenario's route from guidance, or a synthetic street-grid route."""
    try:
        from cosim.guidance import plan_route
        from cosim.scenario import load_scenario, resolve_map_dir, scenario_folder
        from cosim.world.grid import OccupancyGrid

        sc = load_scenario("campus_lights_stops")
        grid = OccupancyGrid.load(resolve_map_dir(sc, scenario_folder("campus_lights_stops")))
        res = plan_route(grid, np.asarray(sc.route.checkpoints, dtype=float),
                         sc.route.start_heading_rad, sc.route.end_heading_rad,
                         sc.planner, sc.vehicle)
        return "campus (guidance)", res.path
    except Exception as e:  # guidance or the map not there: say so and use the synthetic route
        print(f"# campus route from guidance unavailable ({type(e).__name__}: {e}); synthetic street grid used")
        return "campus (synthetic)", sy.campus_like_path()


def drive(kind, path, scenario, stp, noise):
    """Closed-loop figures; noisy ones averaged over NOISE_SEEDS realisations."""
    if not noise:
        return drive_once(kind, path, scenario, stp, None)
    runs = [drive_once(kind, path, scenario, stp, scenario.simulation.seed + i) for i in range(NOISE_SEEDS)]
    out = {k: float(np.mean([r[k] for r in runs])) for k in ("rms", "max", "head_deg", "time", "us_per_tick")}
    out["done"] = all(r["done"] for r in runs)
    return out


def drive_once(kind, path, scenario, stp, noise_seed):
    ctrl = Controller(kind, path, scenario.vehicle, scenario.controller, scenario.simulation.dt_s, stp=stp)
    car = KinematicCar.on_path_start(path, vehicle=scenario.vehicle, dt_s=scenario.simulation.dt_s)
    est_fn = None
    if noise_seed is not None:
        rng = np.random.default_rng(noise_seed)

        def est_fn(c):
            return Estimate(x=c.x + NOISE[0] * rng.standard_normal(), y=c.y + NOISE[0] * rng.standard_normal(),
                            theta=c.theta + NOISE[1] * rng.standard_normal())
    max_time = path.length_m / 0.5 + 60
    t0 = time.perf_counter()
    log = run_closed_loop(ctrl, car, max_time_s=max_time, estimate_fn=est_fn)
    wall = time.perf_counter() - t0
    e = np.abs(log.array("cross_track_error_m"))
    h = log.array("heading_error_rad")
    return dict(rms=float(np.sqrt(np.mean(e ** 2))), max=float(e.max()),
                head_deg=float(np.degrees(np.sqrt(np.mean(h ** 2)))),
                time=log.end_time_s if log.done else math.inf, done=log.done,
                us_per_tick=1e6 * wall / max(len(log.time_s), 1))


def main() -> None:
    scenario = Scenario()
    paths = [("straight 60 m", sy.straight_path(60.0)),
             ("S-curve R10", sy.s_curve_path(radius_m=10.0)),
             ("U-turn R6", sy.u_turn_path(radius_m=6.0)),
             campus_path()]
    rows = []
    tunings = []
    for name, path in paths:
        tuning = tune_stp(path, scenario)
        tunings.append((name, path, tuning))
        for noise in (False, True):
            for kind in KINDS:
                r = drive(kind, path, scenario, tuning.stp, noise)
                rows.append((name, "noisy" if noise else "exact", kind, r))

    print(f"{'path':20s} {'estimate':8s} {'controller':13s} {'rms cte m':>10s} {'max cte m':>10s} "
          f"{'rms head deg':>12s} {'to goal s':>10s}")
    for name, noise, kind, r in rows:
        t = f"{r['time']:.1f}" if r["done"] else "not reached"
        print(f"{name:20s} {noise:8s} {kind:13s} {r['rms']:10.4f} {r['max']:10.4f} {r['head_deg']:12.3f} {t:>10s}")

    print("\navatar vs the best of Stanley and pure pursuit (same path, same estimate):")
    for name, _, _ in tunings:
        for noise in ("exact", "noisy"):
            res = {k: r for n, e, k, r in rows if n == name and e == noise}
            a = res["avatar"]
            others = [res["stanley"], res["pure_pursuit"]]
            best_rms = min(o["rms"] for o in others)
            best_max = min(o["max"] for o in others)
            verdict = []
            verdict.append("rms " + ("ok" if a["rms"] <= best_rms else f"WORSE ({a['rms']:.4f} > {best_rms:.4f})"))
            verdict.append("max " + ("ok" if a["max"] <= best_max else f"WORSE ({a['max']:.4f} > {best_max:.4f})"))
            print(f"  {name:20s} {noise:6s} " + ", ".join(verdict))

    print("\nstp tuning (the seed's grid, 100 candidates x 3 noise runs, whole path each):")
    cores = os.cpu_count() or 1
    t0 = time.perf_counter()
    tune_stp(paths[0][1], scenario, workers=cores, candidates=[0.05, 0.1])
    print(f"  starting {cores} worker processes (once per process): {time.perf_counter() - t0:.2f} s")
    for name, path, tuning in tunings:
        serial = tune_stp(path, scenario, workers=1)
        pooled = tune_stp(path, scenario, workers=cores)
        assert serial.stp == tuning.stp == pooled.stp
        print(f"  {name:20s} {path.length_m:6.1f} m  stp={tuning.stp:.3f} (look-ahead "
              f"{math.ceil(1 / tuning.stp - 1e-9) * path.sample_spacing_m:.2f} m at low speed), "
              f"max error {tuning.tracking_error_m:.3f} m; 1 core {serial.seconds:.3f} s, "
              f"{cores} workers {pooled.seconds:.3f} s (speed-up {serial.seconds / pooled.seconds:.2f}x), "
              f"default {tuning.seconds:.3f} s on {tuning.workers}")
    us = [r["us_per_tick"] for *_, r in rows]
    print(f"\nController.step + KinematicCar.step: median {np.median(us):.1f} us per tick")


if __name__ == "__main__":
    main()
