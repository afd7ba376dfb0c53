"""Milliseconds per tick of the SUMO bridge with 0, 50 and 500 other vehicles and 50 persons,
snapshot by subscriptions vs by per-call getters, in one process.

    .venv/bin/python benchmarks/traffic_step.py [--ticks N] [--grid-junctions K] [--osm FILE.osm]

The net is generated here (netgenerate: a K x K street grid, 150 m blocks, two lanes each way,
sidewalks, crossings, guessed signals) and rasterised at 0.5 m, so the run needs nothing outside
the project; ``--osm`` imports an OSM extract instead (e.g. ../shared/osm/*.osm, a real campus). For each population the bridge is filled (random trips, crossing persons), warmed up,
topped up every 20 ticks (outside the timing) and timed over N ticks of ``SumoBridge.step()``:
  sumo only      libsumo simulation.step() alone: the floor
  subscriptions  the bridge's snapshot from subscription results (the default)
  getters        the same snapshot from per-call getters (getIDList, getPosition, ...)
The ratio columns are against "sumo only" (bridge overhead) and subscriptions (getters' cost).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cosim.scenario import scenario_from_dict  # noqa: E402
from cosim.traffic import SumoBridge  # noqa: E402
from cosim.world.state import VehicleState  # noqa: E402
from cosim.world.net_lanes import read_net  # noqa: E402
from cosim.world.net_raster import RasterOptions, rasterise_net  # noqa: E402
from cosim.world.sumo_tools import sumo_binary  # noqa: E402

POPULATIONS = ((0, 0), (0, 50), (50, 50), (500, 50))
MODES = ("sumo only", "subscriptions", "getters")


def make_net(folder: Path, junctions: int) -> Path:
    net = folder / "grid.net.xml"
    subprocess.run([str(sumo_binary("netgenerate")), "--grid", "--grid.number", str(junctions),
                    "--grid.length", "150", "--default.lanenumber", "2", "--sidewalks.guess",
                    "--crossings.guess", "--tls.guess", "--no-turnarounds", "-o", str(net)],
                   check=True, capture_output=True)
    return net


def run(net: Path, grid, n_vehicles: int, n_persons: int, mode: str, ticks: int) -> tuple[float, float, float]:
    """(median ms per tick, mean vehicles seen, mean persons seen)."""
    sc = scenario_from_dict({"simulation": {"seed": 3}})
    with SumoBridge(net, grid, sc, use_subscriptions=(mode != "getters")) as b:
        b.start(np.zeros((0, 2)), VehicleState(x=-50.0, y=-50.0, theta=0.0))
        b.add_random_vehicles(n_vehicles)
        b.add_crossing_persons(n_persons)
        for _ in range(100):  # let the insertion queue drain
            b.step()
        times, nv, npers = [], [], []
        for k in range(ticks):
            if k % 20 == 0:
                snap = b.step()
                b.add_random_vehicles(max(0, n_vehicles - len(snap.vehicle_ids)))
                b.add_crossing_persons(max(0, n_persons - len(snap.person_ids)))
                continue
            t0 = time.perf_counter()
            if mode == "sumo only":
                b.api.simulation.step()
                b._track_departures()  # keeps the bridge's books (cheap) so later ticks stay valid
            else:
                snap = b.step()
            times.append(time.perf_counter() - t0)
            if mode != "sumo only":
                nv.append(len(snap.vehicle_ids))
                npers.append(len(snap.person_ids))
    return 1e3 * statistics.median(times), float(np.mean(nv)) if nv else float("nan"), \
        float(np.mean(npers)) if npers else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=300)
    ap.add_argument("--grid-junctions", type=int, default=7)
    ap.add_argument("--osm", type=Path, help="an OSM extract to import and use instead of the generated grid")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.osm:
            from cosim.world.osm import import_osm

            r = import_osm(args.osm, "bench", resolution_m=0.5, out_root=Path(tmp))
            net_file, grid, what = r.net_file, r.grid, f"{args.osm.name} ({r.lint.car_edges} car edges)"
            net = read_net(net_file)
        else:
            net_file = make_net(Path(tmp), args.grid_junctions)
            net = read_net(net_file)
            grid = rasterise_net(net, RasterOptions(resolution_m=0.5))
            what = f"{args.grid_junctions} x {args.grid_junctions} junction grid"
        print(f"net: {what}, {len(net.getTrafficLights())} traffic lights, grid {grid.width} x {grid.height} "
              f"at 0.5 m; {args.ticks} ticks of 0.1 s, median per tick")
        print(f"{'vehicles':>8} {'persons':>8} | {'seen v/p':>11} | "
              + " | ".join(f"{m:>13}" for m in MODES) + " | subs/sumo | getters/subs")
        for nv, npers in POPULATIONS:
            res = {m: run(net_file, grid, nv, npers, m, args.ticks) for m in MODES}
            seen = res["subscriptions"]
            cols = " | ".join(f"{res[m][0]:10.3f} ms" for m in MODES)
            print(f"{nv:8d} {npers:8d} | {seen[1]:5.0f}/{seen[2]:<5.0f} | {cols} | "
                  f"{res['subscriptions'][0] / res['sumo only'][0]:8.2f}x | "
                  f"{res['getters'][0] / res['subscriptions'][0]:10.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
