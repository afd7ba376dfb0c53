"""Lanes-mode plan time on the larger shipped OSM campus (montgomery_college_rockville.osm).

Imports the campus into a temporary folder (as `cosim import osm ... --out-root DIR`), picks seeded
routes of 900-1100 m of SUMO route between random car lanes (benchmarks/lane_routes.py) and times
the complete plan (snapping, sumolib's route, lanes, grid window and safety layers, smoothing, speed
profile, on-road check), median of 7 per route, in wall time and in the thread's CPU time (on a shared
machine the wall time counts the other processes' turns too). The lane network is built once (the
guidance node's setup). Goal: <= 50 ms for a 1 km route.

    .venv/bin/python benchmarks/plan_lanes.py [--routes 5] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from lane_routes import import_osm_campus, pick_routes  # noqa: E402

from cosim.guidance import plan_route  # noqa: E402
from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m  # noqa: E402
from cosim.scenario import PlannerConfig, VehicleConfig  # noqa: E402
from cosim.world.grid import OccupancyGrid  # noqa: E402
from cosim.world.lane_network import lane_network_from_net  # noqa: E402
from cosim.world.net_lanes import read_net  # noqa: E402

GOAL_S = 0.050


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--routes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", type=Path, default=None, help="import into this folder (kept) instead of a temporary one")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        t0 = time.perf_counter()
        map_dir, net_file = import_osm_campus("montgomery_college_rockville.osm", root, "mcr")
        t1 = time.perf_counter()
        grid = OccupancyGrid.load(map_dir)
        lanes = lane_network_from_net(read_net(net_file), "mcr")
        vehicle, planner = VehicleConfig(), PlannerConfig(mode="lanes")
        t2 = time.perf_counter()
        graph = lane_graph(lanes, min_turn_radius_m(vehicle))
        t3 = time.perf_counter()
        print(f"montgomery_college_rockville: grid {grid.width} x {grid.height} cells, {len(lanes.lane_ids)} car lanes, "
              f"{len(lanes.conn_dir)} connections; import {t1 - t0:.1f} s, net read + lane network {t2 - t1:.2f} s, "
              f"routing graph {1e3 * (t3 - t2):.0f} ms")
        routes = pick_routes(lanes, graph, args.seed, args.routes, 900.0, 1100.0)
        print("| route | SUMO route m | planned m | lane changes | on road | max curvature 1/m | plan ms (median of 7) "
              "| CPU ms (median of 7) |")
        print("|---|---|---|---|---|---|---|---|")
        worst = worst_cpu = 0.0
        for i, r in enumerate(routes):
            cps = np.array([r.start_xy, r.goal_xy])
            times, cpu = [], []
            for _ in range(7):
                c0 = time.thread_time()
                res = plan_route(grid, cps, r.start_heading_rad, r.goal_heading_rad, planner, vehicle, lanes=lanes)
                cpu.append(time.thread_time() - c0)
                times.append(res.metrics.plan_time_s)
            med, med_cpu = statistics.median(times), statistics.median(cpu)
            worst, worst_cpu = max(worst, med), max(worst_cpu, med_cpu)
            print(f"| {i} {r.start_lane} -> {r.goal_lane} | {r.route_m:.0f} | {res.metrics.distance_m:.0f} | "
                  f"{res.extras['lane_changes']} | {res.metrics.on_road} | {res.extras['max_curvature_per_m']:.3f} | "
                  f"{1e3 * med:.1f} | {1e3 * med_cpu:.1f} |")
        print(f"worst median {1e3 * worst:.1f} ms, CPU {1e3 * worst_cpu:.1f} ms (goal <= {1e3 * GOAL_S:.0f} ms): "
              f"{'ok' if worst <= GOAL_S else 'MISSED'}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0  # a figure, not a gate (`make bench` runs every script)


if __name__ == "__main__":
    sys.exit(main())
