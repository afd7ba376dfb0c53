"""Acceptance of the ego as a road user: seeded routes on the shipped OSM campuses with traffic, and our campus
with dense traffic. Real SUMO, the real FMU, in-process nodes.

OSM: each campus imported into a temporary folder; ``--routes`` routes (default 20) picked by
benchmarks/lane_routes.py between random car lanes 300-800 m of route apart (distance and reachability only),
60 vehicles/h + 60 persons/h, collision threshold 0.1 m (the default), end time 600 s.
Campus: campus_lights_stops with 300 vehicles/h + 300 persons/h, seeds 1..``--seeds``.

Per run: end reason, sim time, contacts while moving (> 0.1 m/s) and standing by kind, SUMO's ego
collisions (as collider), red lights run, the longest wait standing for another road user (a red light
is not one) with its reason. Totals per set.

    .venv/bin/python benchmarks/acceptance_lanes.py [--routes 20] [--seeds 10] [--only osm|campus]
        [--pick quito_10 ...] [--keep DIR]

``--pick`` runs only the named runs (``quito_NN``, ``mcr_NN``, ``campus_dense_S``); ``--keep`` keeps the
run folders (log.csv, summary.json, SUMO's outputs) under DIR.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from lane_routes import import_osm_campus, pick_routes  # noqa: E402

from cosim import paths  # noqa: E402
from cosim.guidance.lanes_mode import lane_graph, min_turn_radius_m  # noqa: E402
from cosim.master import RunOptions, run_scenario  # noqa: E402
from cosim.report.runlog import read_log  # noqa: E402
from cosim.scenario import VehicleConfig, load_scenario, scenario_from_dict, scenario_to_dict  # noqa: E402
from cosim.tick_rules import WAIT_REASONS  # noqa: E402
from cosim.world.lane_network import load_lane_network  # noqa: E402

MOVING_MPS = 0.1
#: the ego stands (waits) below this speed (m/s)
STANDING_MPS = 0.05


def longest_wait(log_csv: Path, dt_s: float) -> tuple[float, str]:
    """The longest spell standing with a wait-for-a-road-user reason binding: (seconds, reason)."""
    log = read_log(log_csv)
    waiting = (log["v_mps"] < STANDING_MPS) & np.isin(log["reason"], sorted(WAIT_REASONS))
    best, best_reason, run, start = 0, "", 0, 0
    for i, w in enumerate(waiting):
        run = run + 1 if w else 0
        if w and run == 1:
            start = i
        if run > best:
            best, best_reason = run, str(log["reason"][start])
    return best * dt_s, best_reason
CAMPUSES = (("uce_quito.osm", "quito"), ("montgomery_college_rockville.osm", "mcr"))


def run_one(sc, scenario_dir: Path, out: Path) -> dict:
    t0 = time.perf_counter()
    try:
        res = run_scenario(sc, scenario_dir, RunOptions(transport="inprocess", out=out, progress=False, plots=False,
                                                        animation=False))
        s = res.summary
    except Exception as e:  # noqa: BLE001 - a failed run is a row of the table
        return {"end": f"error: {str(e)[:60]}", "reached": False, "wall": time.perf_counter() - t0}
    moving = [c for c in s["contacts"] if c["speed_mps"] > MOVING_MPS]
    standing = [c for c in s["contacts"] if c["speed_mps"] <= MOVING_MPS]
    sumo = s.get("sumo_ego_collisions") or {}
    return {"end": s["end_reason"], "reached": s["reached_goal"], "sim": s["sim_time_s"], "dist": s["distance_driven_m"],
            "plan": s["plan"].get("distance_m", math.nan), "moving": moving, "standing": standing,
            "sumo": sumo.get("count"), "sumo_collider": sumo.get("as_collider"), "red": s["red_lights_run"],
            "cte": s["cross_track_error_rms_m"], "lane": s.get("lane_offset_rms_m"), "wall": time.perf_counter() - t0,
            "wait": longest_wait(out / "log.csv", sc.simulation.dt_s)}


def _kinds(contacts: list[dict]) -> str:
    if not contacts:
        return "0"
    return ", ".join(f"{c['kind']} {c['other_id'] or '-'} t={c['time_s']:.1f}" for c in contacts)


def print_rows(title: str, rows: list[tuple[str, dict]]) -> None:
    print(f"\n{title}")
    print("| run | end | sim s | driven / plan m | CTE rms | lane offset rms | contacts moving | contacts standing | SUMO ego (collider) | red | longest wait s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, r in rows:
        if "sim" not in r:
            print(f"| {name} | {r['end']} | | | | | | | | | |")
            continue
        wait_s, wait_reason = r["wait"]
        lane = f"{r['lane']:.3f}" if r["lane"] is not None else "-"
        print(f"| {name} | {r['end']} | {r['sim']:.1f} | {r['dist']:.0f} / {r['plan']:.0f} | {r['cte']:.3f} | {lane} | "
              f"{_kinds(r['moving'])} | {_kinds(r['standing'])} | {r['sumo']} ({r['sumo_collider']}) | {r['red']} | "
              f"{wait_s:.1f} {wait_reason} |")
    ok = [r for _, r in rows if r.get("reached")]
    moving = sum(len(r.get("moving", [])) for _, r in rows)
    standing = sum(len(r.get("standing", [])) for _, r in rows)
    collider = sum(r.get("sumo_collider") or 0 for _, r in rows)
    red = sum(r.get("red", 0) for _, r in rows)
    wait = max((r["wait"][0] for _, r in rows if "wait" in r), default=0.0)
    print(f"total: {len(ok)} of {len(rows)} reach the goal; contacts while moving {moving}, standing {standing}; "
          f"SUMO ego as collider {collider}; red lights run {red}; longest wait for a road user {wait:.1f} s")


def osm_set(osm: str, name: str, n: int, seed: int, tmp: Path, pick: set[str] | None = None,
            runs: Path | None = None) -> list[tuple[str, dict]]:
    map_dir, net_file = import_osm_campus(osm, tmp, name)
    lanes = load_lane_network(net_file)
    routes = pick_routes(lanes, lane_graph(lanes, min_turn_radius_m(VehicleConfig())), seed, n, 300.0, 800.0)
    base = scenario_to_dict(load_scenario("campus_lights_stops"))
    rows = []
    for i, r in enumerate(routes):
        d = dict(base)
        d.update(name=f"{name}_{i:02d}", description=f"{r.start_lane} -> {r.goal_lane}", map=str(map_dir))
        d["route"] = {"checkpoints": [list(r.start_xy), list(r.goal_xy)],
                      "start_heading_deg": math.degrees(r.start_heading_rad),
                      "end_heading_deg": math.degrees(r.goal_heading_rad)}
        d["events"] = {}
        d["traffic"] = {"vehicles_per_hour": 60.0, "persons_per_hour": 60.0}
        d["simulation"] = dict(base["simulation"], end_time_s=600.0, seed=seed + i)
        sc = scenario_from_dict(d, where=f"acceptance route {name}_{i:02d}")
        if pick and sc.name not in pick:
            continue
        rows.append((f"{name}_{i:02d} ({r.route_m:.0f} m)", run_one(sc, tmp, (runs or tmp / "runs") / sc.name)))
        print(f"  {rows[-1][0]}: {rows[-1][1]['end']} ({rows[-1][1]['wall']:.0f} s)", file=sys.stderr, flush=True)
    return rows


def campus_set(n_seeds: int, tmp: Path, pick: set[str] | None = None, runs: Path | None = None) -> list[tuple[str, dict]]:
    base = scenario_to_dict(load_scenario("campus_lights_stops"))
    rows = []
    for seed in range(1, n_seeds + 1):
        d = dict(base)
        d["traffic"] = dict(base["traffic"], vehicles_per_hour=300.0, persons_per_hour=300.0)
        d["simulation"] = dict(base["simulation"], seed=seed)
        d["name"] = f"campus_dense_{seed}"
        sc = scenario_from_dict(d, where=f"campus dense seed {seed}")
        if pick and sc.name not in pick:
            continue
        rows.append((f"seed {seed}", run_one(sc, paths.SCENARIOS_DIR, (runs or tmp / "runs") / sc.name)))
        print(f"  seed {seed}: {rows[-1][1]['end']} ({rows[-1][1]['wall']:.0f} s)", file=sys.stderr, flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--routes", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1, help="seed of the route picking")
    ap.add_argument("--only", choices=["osm", "campus"], default=None)
    ap.add_argument("--pick", nargs="*", default=None, help="run only these (quito_10, mcr_03, campus_dense_4, ...)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the run folders under this folder")
    args = ap.parse_args()
    pick = set(args.pick) if args.pick else None
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        if args.only in (None, "osm"):
            for osm, name in CAMPUSES:
                print_rows(f"{osm}: {args.routes} routes, 300-800 m, 60 veh/h + 60 persons/h",
                           osm_set(osm, name, args.routes, args.seed, tmp, pick, args.keep))
        if args.only in (None, "campus"):
            print_rows(f"campus_lights_stops, 300 veh/h + 300 persons/h, seeds 1-{args.seeds}",
                       campus_set(args.seeds, tmp, pick, args.keep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
