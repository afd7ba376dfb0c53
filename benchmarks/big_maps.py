"""Maps whose size does not matter: import, plan, set-up and peak memory on a 5 km grid net and an OSM campus.

    .venv/bin/python benchmarks/big_maps.py [--work DIR [--reuse]] [--maps grid5km,montgomery] [--resolution 0.2]

Two maps, both made here under --work (a temporary folder by default):

* ``grid5km``: ``netgenerate --grid --grid.number 41 --grid.length 125 --default.lanenumber 1``
  (5 km x 5 km), its grid rasterised as tiles (what `cosim import` writes);
* ``montgomery``: `cosim import osm ../shared/osm/montgomery_college_rockville.osm` (the larger
  shipped campus, read where it is, never copied into the project).

Per map it prints: import time and peak memory; the plan time (lanes mode, best and median of 5)
of a route of 1-2 km between two car lanes picked by distance; a run's set-up time and the peak
memory of the master in-process and over Zenoh (each of the four node processes too), with the
time from the start of `run_scenario` to tick 0, with where the set-up's time goes (over Zenoh SUMO's
own net load runs in a thread while guidance sets up and plans: it overlaps that part); and the peak
of libsumo alone loading the same net in the same Python. Every figure comes from its own process (peak = /proc VmHWM), so one does
not inherit another's. Goals: master <= libsumo alone + 300 MB, each node <= 300 MB, Zenoh set-up
<= 3 s, plan <= 0.1 s (and <= 50 ms for the campus's route of about 1 km).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OSM_CAMPUS = ROOT.parent / "shared" / "osm" / "montgomery_college_rockville.osm"
GOALS = {"master_above_libsumo_mb": 300.0, "node_mb": 300.0, "zenoh_setup_s": 3.0, "plan_s": 0.1}
RUN_TICKS = 100


def vm_hwm_mb(pid: int | str = "self") -> float:
    """Peak resident memory of a process (VmHWM), MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def child(step: str, *args: str) -> dict:
    """Run one step of this script in a fresh Python; its last stdout line is a JSON object."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, __file__, "--step", step, *args], cwd=ROOT, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"step {step} {' '.join(args)} failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- steps (each in its own process)
def step_import(work: Path, name: str, resolution_m: float) -> dict:
    t0 = time.perf_counter()
    if name == "grid5km":
        from cosim.world.grid import OccupancyGrid
        from cosim.world.net_raster import RasterOptions, rasterise_net
        from cosim.world.sumo_tools import sumo_binary

        net_dir = work / "sumo_nets" / name
        net_dir.mkdir(parents=True, exist_ok=True)
        net_file = net_dir / f"{name}.net.xml"
        subprocess.run([str(sumo_binary("netgenerate")), "--grid", "--grid.number", "41", "--grid.length", "125",
                        "--default.lanenumber", "1", "--output-file", str(net_file)],
                       check=True, capture_output=True)
        t_net = time.perf_counter() - t0
        map_dir = work / "maps" / name
        grid = rasterise_net(net_file, RasterOptions(resolution_m=resolution_m), name=name,
                             source={"kind": "net", "file": net_file.name}, tiles_dir=map_dir)
        grid.save(map_dir)
        grid = OccupancyGrid.load(map_dir)
    else:
        from cosim.world.grid import OccupancyGrid
        from cosim.world.osm import import_osm

        import_osm(OSM_CAMPUS, name, resolution_m=resolution_m, out_root=work)
        t_net = float("nan")
        grid = OccupancyGrid.load(work / "maps" / name)
    return {"import_s": time.perf_counter() - t0, "netgenerate_s": t_net, "cells": grid.width * grid.height,
            "width": grid.width, "height": grid.height, "tiled": grid.tiled,
            "extent_km": [round(grid.extent_m[0] / 1000, 2), round(grid.extent_m[1] / 1000, 2)],
            "peak_mb": vm_hwm_mb()}


def step_libsumo(net_file: Path) -> dict:
    import libsumo

    before = vm_hwm_mb()
    t0 = time.perf_counter()
    libsumo.start(["sumo", "-n", str(net_file), "--no-step-log", "--no-warnings"])
    libsumo.simulationStep()
    t = time.perf_counter() - t0
    libsumo.close()
    return {"load_s": t, "peak_mb": vm_hwm_mb(), "python_mb": before}


def _lane_point(lane, at: float = 0.5):
    """(x, y, heading_deg) at a share of a lane's length."""
    from sumolib.geomhelper import positionAtShapeOffset

    shape = lane.getShape()
    s = at * lane.getLength()
    x, y = positionAtShapeOffset(shape, s)
    x2, y2 = positionAtShapeOffset(shape, min(lane.getLength(), s + 1.0))
    x1, y1 = positionAtShapeOffset(shape, max(0.0, s - 1.0))
    return x, y, math.degrees(math.atan2(y2 - y1, x2 - x1))


def step_route(work: Path, name: str, want_m: tuple[float, float]) -> dict:
    """A start and a goal lane 1-2 km of route apart (picked by distance, deterministic) -> a scenario file."""
    import numpy as np

    from cosim.world.net_lanes import is_car_lane, largest_component_edges, read_net

    net = read_net(work / "sumo_nets" / name / f"{name}.net.xml")
    edges = sorted((e for e in largest_component_edges(net) if e.getLength() > 40.0), key=lambda e: e.getID())
    lanes = [next(l for l in e.getLanes() if is_car_lane(l)) for e in edges]
    mids = np.array([_lane_point(l)[:2] for l in lanes])
    lo, hi = mids.min(axis=0), mids.max(axis=0)
    centre = 0.5 * (lo + hi)
    start_i = int(np.argmin(np.hypot(*(mids - (centre - 0.2 * (hi - lo))).T)))
    d = np.hypot(*(mids - mids[start_i]).T)
    target = 0.5 * (want_m[0] + want_m[1]) * 0.75  # a route is longer than the straight line
    for j in np.argsort(np.abs(d - target)):
        route, cost = net.getShortestPath(edges[start_i], edges[int(j)], vClass="passenger")
        if route is None:
            continue
        length = sum(e.getLength() for e in route[1:-1]) + 0.5 * edges[start_i].getLength() + \
            0.5 * edges[int(j)].getLength()
        if want_m[0] <= length <= want_m[1]:
            break
    else:
        raise SystemExit(f"{name}: no route of {want_m} m")
    sx, sy, sh = _lane_point(lanes[start_i])
    gx, gy, gh = _lane_point(lanes[int(j)])
    sc_dir = work / "scenarios"
    sc_dir.mkdir(exist_ok=True)
    sc_file = sc_dir / f"{name}.toml"
    sc_file.write_text(f'''name = "{name}_bench"
map = "../maps/{name}"

[route]
checkpoints = [[{sx:.3f}, {sy:.3f}], [{gx:.3f}, {gy:.3f}]]
start_heading_deg = {sh:.3f}
end_heading_deg = {gh:.3f}

[traffic]
vehicles_per_hour = 0.0
persons_per_hour = 0.0

[simulation]
seed = 1
end_time_s = 600.0
''')
    return {"scenario": str(sc_file), "sumo_route_m": round(length, 1), "straight_m": round(float(d[int(j)]), 1)}


def step_plan(scenario_file: Path, repeats: int) -> dict:
    import numpy as np

    from cosim.guidance import plan_route
    from cosim.scenario import load_scenario, resolve_map_dir, resolve_net_file
    from cosim.world.grid import OccupancyGrid
    from cosim.world.lane_network import load_lane_network

    sc = load_scenario(scenario_file)
    t0 = time.perf_counter()
    grid = OccupancyGrid.load(resolve_map_dir(sc, scenario_file.parent))
    lanes = load_lane_network(resolve_net_file(sc, scenario_file.parent))
    t_load = time.perf_counter() - t0
    cps = np.asarray(sc.route.checkpoints, float)
    times, res = [], None
    for _ in range(repeats + 1):  # the first warms numba's and sumolib's caches
        t = time.perf_counter()
        res = plan_route(grid, cps, sc.route.start_heading_rad, sc.route.end_heading_rad, sc.planner, sc.vehicle,
                         lanes=lanes)
        times.append(time.perf_counter() - t)
    m = res.metrics.to_json()
    return {"load_s": t_load, "first_s": times[0], "best_s": min(times[1:]), "median_s": statistics.median(times[1:]),
            "distance_m": m["distance_m"], "on_road": m["on_road"], "peak_mb": vm_hwm_mb()}


def _time_setup_parts() -> dict[str, float]:
    """Wrap the steps of the master's set-up so each one's wall time adds up under its name (until tick 0)."""
    import cosim.master as master_mod
    from cosim.bus.transport import InProcessTransport
    from cosim.bus.zenoh_bus import ZenohTransport
    from cosim.traffic.bridge import SumoBridge

    parts: dict[str, float] = {}
    done = {"tick0": False}

    def timed(label, fn, by_arg=False):
        def wrapper(*a, **kw):
            t = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                if not done["tick0"]:
                    key = f"{label} {a[1]}" if by_arg else label
                    parts[key] = parts.get(key, 0.0) + time.perf_counter() - t
        return wrapper

    master_mod.Master._load_world = timed("load world (grid, lanes, route)", master_mod.Master._load_world)
    master_mod.cached_lane_network = timed("lane cache", master_mod.cached_lane_network)
    for cls in (InProcessTransport, ZenohTransport):
        cls.open = timed("transport open (node spawn + discovery)", cls.open)
        cls.setup = timed("node setup", cls.setup, by_arg=True)
    many = ZenohTransport.setup_many  # the set-ups sent at once (ZenohTransport.setup sends one this way too)

    def setup_many(self, configs, while_nodes_work=None):
        if len(configs) == 1:
            return many(self, configs, while_nodes_work)
        label = f"node setups {'+'.join(configs)} (at once{', the FMU and bridge meanwhile' if while_nodes_work else ''})"
        return timed(label, many)(self, configs, while_nodes_work)
    ZenohTransport.setup_many = setup_many
    master_mod.Master._plan = timed("guidance set-up and first plan", master_mod.Master._plan)
    master_mod.tuned_stp = timed("stp tuning", master_mod.tuned_stp)
    master_mod.open_vehicle = timed("vehicle FMU", master_mod.open_vehicle)
    SumoBridge.start = timed("SUMO bridge start", SumoBridge.start)
    SumoBridge._setup = timed("  of it bridge set-up (demand, ego, warm-up)", SumoBridge._setup)
    # SUMO's own load of the net: over Zenoh in a thread while the nodes start (it overlaps the parts above)
    SumoBridge.load = timed("SUMO's own net load (libsumo)", SumoBridge.load)
    parts["_done"] = done  # type: ignore[assignment]
    return parts


def step_run(scenario_file: Path, transport: str, out: Path) -> dict:
    from cosim.bus.zenoh_session import free_loopback_endpoint
    from cosim.master import RunOptions, run_scenario
    from cosim.scenario import load_scenario

    sc = load_scenario(scenario_file)
    marks: dict[str, float] = {}
    nodes: dict[str, float] = {}
    parts = _time_setup_parts()

    def observe(master, tick, phase):
        if tick == 0 and phase == "traffic" and "tick0" not in marks:
            marks["tick0"] = time.perf_counter()
            parts["_done"]["tick0"] = True
        if phase == "end" and tick == RUN_TICKS - 1:
            import psutil

            for p in psutil.Process().children(recursive=True):  # the launcher's children: `cosim node NAME ...`
                cmd = " ".join(p.cmdline()).split()
                if "node" in cmd:
                    nodes[cmd[cmd.index("node") + 1]] = vm_hwm_mb(p.pid)

    opt = RunOptions(transport=transport, out=out, progress=False, plots=False, animation=False,
                     max_ticks=RUN_TICKS, endpoint=free_loopback_endpoint() if transport == "zenoh" else None,
                     tick_observer=observe, stop_when_lost=False)
    t0 = time.perf_counter()
    s = run_scenario(sc, scenario_file.parent, opt).summary
    return {"setup_s": s["setup_wall_time_s"], "to_tick0_s": marks.get("tick0", float("nan")) - t0,
            "ticks": s["ticks"], "tick_mean_us": s.get("tick_mean_us"), "master_peak_mb": vm_hwm_mb(),
            "nodes_peak_mb": nodes, "plan_time_s": s["plan"]["plan_time_s"], "plan_distance_m": s["plan"]["distance_m"],
            "setup_parts_s": {k: round(v, 3) for k, v in parts.items() if k != "_done"}}


# ----------------------------------------------------------------------------- the table
def bench_map(work: Path, name: str, resolution_m: float, reuse: bool = False) -> dict:
    done = work / "imports" / f"{name}.json"
    if reuse and done.is_file():  # the map made by an earlier run of this script in the same --work
        r = {"import": json.loads(done.read_text())}
    else:
        r = {"import": child("import", str(work), name, str(resolution_m))}
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(json.dumps(r["import"]))
    net_file = work / "sumo_nets" / name / f"{name}.net.xml"
    r["libsumo"] = child("libsumo", str(net_file))
    r["route"] = child("route", str(work), name)
    sc_file = Path(r["route"]["scenario"])
    r["plan"] = child("plan", str(sc_file))
    for kind in ("warmup", "inprocess", "zenoh"):  # an earlier run of this script (--reuse) left its runs there
        shutil.rmtree(work / "runs" / f"{name}-{kind}", ignore_errors=True)
    child("run", str(sc_file), "inprocess", str(work / "runs" / f"{name}-warmup"))  # stp tuning cache, numba
    r["inprocess"] = child("run", str(sc_file), "inprocess", str(work / "runs" / f"{name}-inprocess"))
    r["zenoh"] = child("run", str(sc_file), "zenoh", str(work / "runs" / f"{name}-zenoh"))
    return r


def print_table(results: dict[str, dict]) -> None:
    def ok(flag: bool) -> str:
        return "ok" if flag else "MISSED"

    for name, r in results.items():
        im, ls, pl, ip, zn = r["import"], r["libsumo"], r["plan"], r["inprocess"], r["zenoh"]
        print(f"\n{name}: {im['extent_km'][0]} x {im['extent_km'][1]} km, grid {im['width']} x {im['height']} "
              f"= {im['cells'] / 1e6:.0f} M cells ({'tiles' if im['tiled'] else 'PNG'}); route "
              f"{r['route']['sumo_route_m']:.0f} m by SUMO's router")
        print(f"  import                  {im['import_s']:7.2f} s   peak {im['peak_mb']:7.0f} MB")
        print(f"  libsumo alone           {ls['load_s']:7.2f} s   peak {ls['peak_mb']:7.0f} MB")
        print(f"  plan (lanes)            {pl['best_s'] * 1000:7.1f} ms best, {pl['median_s'] * 1000:.1f} ms median, "
              f"first {pl['first_s'] * 1000:.0f} ms; {pl['distance_m']:.0f} m, on road {pl['on_road']}   "
              f"{ok(pl['median_s'] <= GOALS['plan_s'])} (<= {GOALS['plan_s']} s)")
        for label, run in (("in-process", ip), ("zenoh", zn)):
            above = run["master_peak_mb"] - ls["peak_mb"]
            print(f"  run {label:11}         set-up {run['setup_s']:5.2f} s (to tick 0 {run['to_tick0_s']:5.2f} s), "
                  f"master peak {run['master_peak_mb']:5.0f} MB = libsumo + {above:4.0f} MB "
                  f"{ok(above <= GOALS['master_above_libsumo_mb'])}"
                  + (f", zenoh set-up {ok(run['setup_s'] <= GOALS['zenoh_setup_s'])} (<= 3 s)"
                     if label == "zenoh" else ""))
        for label, run in (("in-process", ip), ("zenoh", zn)):
            print(f"  set-up parts ({label}): " + ", ".join(f"{k} {v:.2f} s" for k, v in run["setup_parts_s"].items()))
        nodes = zn["nodes_peak_mb"]
        print("  node peaks (zenoh)      " + ", ".join(f"{k} {v:.0f} MB" for k, v in sorted(nodes.items()))
              + f"   {ok(bool(nodes) and max(nodes.values()) <= GOALS['node_mb'])} (<= 300 MB)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, default=None, help="folder for the maps and runs (default: a temporary one)")
    ap.add_argument("--maps", default="grid5km,montgomery")
    ap.add_argument("--resolution", type=float, default=0.2)
    ap.add_argument("--reuse", action="store_true",
                    help="keep the maps an earlier run imported into --work (and report that run's import figures)")
    ap.add_argument("--step", default=None, help=argparse.SUPPRESS)
    ap.add_argument("args", nargs="*", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.step:
        fn = {"import": lambda: step_import(Path(a.args[0]), a.args[1], float(a.args[2])),
              "libsumo": lambda: step_libsumo(Path(a.args[0])),
              "route": lambda: step_route(Path(a.args[0]), a.args[1], (1000.0, 2000.0)),
              "plan": lambda: step_plan(Path(a.args[0]), 5),
              "run": lambda: step_run(Path(a.args[0]), a.args[1], Path(a.args[2]))}[a.step]
        print(json.dumps(fn()))
        return 0
    if not OSM_CAMPUS.is_file() and "montgomery" in a.maps:
        raise SystemExit(f"{OSM_CAMPUS} not found (the shipped campuses live in ../shared/osm beside the project)")
    with tempfile.TemporaryDirectory(prefix="big_maps-") as tmp:
        work = a.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = {name: bench_map(work, name, a.resolution, a.reuse) for name in a.maps.split(",")}
    print_table(results)
    print(json.dumps(results), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
