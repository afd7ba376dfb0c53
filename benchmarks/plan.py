"""Plan-time benchmark: the complete plan (safety matrix + search + smoothing) on two maps, and the
compiled search cores against plain heapq implementations of the same searches, in this process.

Maps: the seed's IST_campus (../shared/seed_maps, 1708 x 1708 cells at 0.176 m) with a two-leg
route (the seed's start and goal plus a checkpoint half way along its stored route), and our
campus (maps/campus, scenario campus_lights_stops: three checkpoints); a synthetic 300 m x 300 m
street grid stands in for any map that is missing. Goals: < 0.5 s on IST_campus in both modes,
< 0.2 s on our campus.

    .venv/bin/python benchmarks/plan.py
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from plan_baseline import lattice_search_heapq, seed_search_heapq  # noqa: E402

from cosim.guidance import plan_route  # noqa: E402
from cosim.guidance.core import (LOSS_VELOCITY, LatticeWorkspace, lattice_backtrack,  # noqa: E402
                                 run_lattice_search, seed_search)
from cosim.guidance.lattice import build_lattice  # noqa: E402
from cosim.guidance.default_mode import _lead_anchor, _snap_node  # noqa: E402
from cosim.guidance.planner import forbidden_distance_m, grid_gap_cells  # noqa: E402
from cosim.guidance.route_search import WIDE_TURN_RAD  # noqa: E402
from cosim.guidance.safety import safety_layers, seed_safety_matrix  # noqa: E402
from cosim.guidance.seed import grid_gap_px, orientation_to_move, road_mark_weights, snap_point  # noqa: E402
from cosim.scenario import PlannerConfig, VehicleConfig  # noqa: E402
from cosim.world.grid import OccupancyGrid  # noqa: E402

SHARED = ROOT.parent / "shared"
REPEATS = 7


def ist_campus():
    import scipy.io as sio

    folder = SHARED / "seed_maps" / "IST_campus"
    if not folder.is_dir():
        return None
    occ = sio.loadmat(folder / "occupancy_matrix.mat", mat_dtype=True)["occupancy_matrix"].astype(np.uint8)
    s = float(sio.loadmat(folder / "map_information.mat")["meters_from_MAP"].ravel()[0])
    grid = OccupancyGrid(occ, s, (0.0, (occ.shape[0] - 1) * s), name="IST_campus (seed)")
    pts = sio.loadmat(folder / "path_points.mat", mat_dtype=True)["path_points"]
    path = sio.loadmat(folder / "sampled_path_0.05_meters.mat")["sampled_path"]
    mid = np.round(path[len(path) // 2])
    px = np.vstack([pts[0], mid, pts[-1]])
    cps = grid.cell_to_world(np.column_stack([px[:, 1] - 1, px[:, 0] - 1]))
    ori = sio.loadmat(folder / "path_orientation.mat", mat_dtype=True)["path_orientation"].ravel()
    return grid, cps, math.radians(ori[0]), math.radians(ori[1]), PlannerConfig(), VehicleConfig()


def our_campus():
    try:
        from cosim.scenario import load_scenario, resolve_map_dir, scenario_folder

        sc = load_scenario("campus_lights_stops")
        grid = OccupancyGrid.load(resolve_map_dir(sc, scenario_folder("campus_lights_stops")))
        grid.name = "campus (maps/campus)"
        return (grid, np.array(sc.route.checkpoints), sc.route.start_heading_rad,
                sc.route.end_heading_rad, sc.planner, sc.vehicle)
    except Exception:
        return None


def synthetic_city(size_m: float = 300.0, res: float = 0.2, block_m: float = 60.0, road_m: float = 10.0):
    n = int(size_m / res)
    codes = np.zeros((n, n), np.uint8)
    for k in range(int(size_m // block_m) + 1):
        a = int(k * block_m / res)
        codes[a:a + int(road_m / res), :] = 1
        codes[:, a:a + int(road_m / res)] = 1
    grid = OccupancyGrid(codes, res, (0.0, (n - 1) * res), name="synthetic street grid 300 m")
    cps = np.array([[5.0, 5.0], [185.0, 125.0], [245.0, 245.0]])
    return grid, cps, 0.0, math.pi / 2, PlannerConfig(), VehicleConfig()


def time_plans(grid, cps, h0, h1, planner, vehicle):
    plan_route(grid, cps, h0, h1, planner, vehicle)  # JIT warm-up (and numba cache load)
    times = []
    for _ in range(REPEATS):
        r = plan_route(grid, cps, h0, h1, planner, vehicle)
        times.append(r.metrics.plan_time_s)
    return statistics.median(times), min(times), r


def default_legs(grid, cps, h0, h1, planner, vehicle):
    """The lattice and the legs plan_route searches (start anchor, checkpoints, end anchor)."""
    res = grid.resolution_m
    layers = safety_layers(grid.codes, res, planner.safe_distance_m, forbidden_distance_m(planner, vehicle))
    gap = grid_gap_cells(grid, planner)
    lead = max(1.0, 1.5 * gap * res)
    a0, _ = _lead_anchor(grid, layers.admissible, cps[0], np.array([math.cos(h0), math.sin(h0)]), lead)
    b0, _ = _lead_anchor(grid, layers.admissible, cps[-1], -np.array([math.cos(h1), math.sin(h1)]), lead)
    lat = build_lattice(layers.admissible, layers.weight_at, lambda r, c: road_mark_weights(grid.codes[r, c]), gap,
                        planner.headings,
                        offset=tuple(int(v) for v in grid.world_to_cell(a0)))
    anchors = [a0] + list(cps[1:-1]) + [b0]
    nodes = [_snap_node(lat, grid, p, 4.0 * gap) for p in anchors]
    return lat, nodes, lat.nearest_heading(h0), lat.nearest_heading(h1), gap * res / 10.0


def compare_lattice(grid, cps, h0, h1, planner, vehicle):
    lat, nodes, hs, he, gain = default_legs(grid, cps, h0, h1, planner, vehicle)
    args = (lat.edge_ok, lat.weight, lat.mark, lat.moves, lat.move_len, lat.move_angle, lat.max_turn)
    t_core = t_base = 0.0
    ws = LatticeWorkspace(lat.rows * lat.cols * lat.headings * 2)
    state = (hs, 0.0, 0.0, 0.0, False)
    same = True
    for k in range(len(nodes) - 1):
        tgt_h = he if k == len(nodes) - 2 else -1
        leg = (nodes[k], state[0], state[1], state[2], state[3], state[4], nodes[k + 1], tgt_h, LOSS_VELOCITY, gain)
        run_lattice_search(ws, *args, *leg, 1.0, WIDE_TURN_RAD[lat.headings])  # warm
        t = time.perf_counter()
        ok, goal = run_lattice_search(ws, *args, *leg, 1.0, WIDE_TURN_RAD[lat.headings])
        states = lattice_backtrack(ws.parent, goal)
        t_core += time.perf_counter() - t
        cost, vel, om = ws.cost, ws.vel, ws.om
        t = time.perf_counter()
        ok_b, states_b = lattice_search_heapq(*args, *leg, WIDE_TURN_RAD[lat.headings])
        t_base += time.perf_counter() - t
        same &= ok == ok_b and list(states) == states_b
        state = (int((goal >> 1) % lat.headings), float(vel[goal]), float(om[goal]), float(cost[goal]), True)
    return t_core, t_base, same


def compare_seed(grid, cps, h0, planner):
    res = grid.resolution_m
    gap = grid_gap_px(res)
    safe = seed_safety_matrix(grid.codes, res, planner.safe_distance_m, 1.0)
    rows, cols = np.arange(0, grid.height, gap), np.arange(0, grid.width, gap)
    sub = np.ix_(rows, cols)
    weight = np.ascontiguousarray((1.0 - safe / float(safe.max()))[sub])
    free = grid.codes[sub] != 0
    mark = np.ascontiguousarray(road_mark_weights(grid.codes)[sub])
    rc = grid.world_to_cell(cps)
    snapped = [snap_point(np.array([c + 1, r + 1]), grid.codes, gap) for r, c in rc]
    g = [((y - 1) // gap, (x - 1) // gap) for x, y in snapped]
    gain = 1.0 + gap * res / 10.0
    move = orientation_to_move(math.degrees(h0) % 360)
    t_core = t_base = 0.0
    for k in range(len(g) - 1):
        first = k == 0
        leg = (free, weight != 1.0, weight, mark, g[k][0], g[k][1], g[k + 1][0], g[k + 1][1],
               0.0, 0.0, -1, 0.0, 0.0, first, move, LOSS_VELOCITY, gain)
        seed_search(*leg)
        t = time.perf_counter()
        seed_search(*leg)
        t_core += time.perf_counter() - t
        t = time.perf_counter()
        seed_search_heapq(free, weight != 1.0, weight, mark, g[k], g[k + 1], move if first else None,
                          LOSS_VELOCITY, gain)
        t_base += time.perf_counter() - t
    return t_core, t_base


def main() -> None:
    print(f"plan benchmark (median of {REPEATS} warm runs; heapq baselines in this process)")
    maps = [("IST_campus", ist_campus() or synthetic_city()), ("campus", our_campus() or synthetic_city())]
    for label, (grid, cps, h0, h1, planner, vehicle) in maps:
        print(f"\n{grid.name}: {grid.height} x {grid.width} cells at {grid.resolution_m:.3f} m, "
              f"{len(cps) - 1} legs")
        for mode, headings in (("default", 8), ("default", 16), ("seed", 8)):
            pc = dataclasses.replace(planner, mode=mode, headings=headings)
            med, best, r = time_plans(grid, cps, h0, h1, pc, vehicle)
            m = r.metrics
            print(f"  plan {mode:7s} {headings:2d} headings: {med * 1e3:7.1f} ms (best {best * 1e3:6.1f}) "
                  f"| {m.distance_m:6.1f} m, errors {m.initial_orientation_error_deg:4.1f}/"
                  f"{m.final_orientation_error_deg:4.1f} deg, on_road {m.on_road}")
            if "timing_s" in r.extras:
                print("      last run: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in r.extras["timing_s"].items()))
        for headings in (8, 16):
            pc = dataclasses.replace(planner, mode="default", headings=headings)
            t_core, t_base, same = compare_lattice(grid, cps, h0, h1, pc, vehicle)
            print(f"  search lattice {headings:2d}: numba {t_core * 1e3:7.1f} ms, heapq {t_base * 1e3:8.1f} ms, "
                  f"ratio {t_base / t_core:6.1f}x, same route {same}")
        t_core, t_base = compare_seed(grid, cps, h0, planner)
        print(f"  search seed cells : numba {t_core * 1e3:7.1f} ms, heapq {t_base * 1e3:8.1f} ms, "
              f"ratio {t_base / t_core:6.1f}x")


if __name__ == "__main__":
    main()
