#!/usr/bin/env python3
"""Figures of `cosim import net|sumocfg` and of left-hand traffic, on files SUMO's own tools make here.

    .venv/bin/python benchmarks/sumo_material.py

1. A configuration (netgenerate grid 200 m x 200 m, randomTrips cars and walkers, a TLS program):
   import time, then a run east through the signalised centre with 300 vehicles/h of the scenario's
   own on top: which traffic the car met, its lane offset, contacts.
2. The same grid built left-hand (netgenerate --lefthand), one car lane each way, SUMO traffic about:
   a far-side and a near-side turn; the car's and SUMO's cars' side of the road axis (+ = left).
3. Two car lanes each way, left-hand: the lane before the far-side (right) turn.
The tests (tests/test_master_sumo_material.py) assert these; this prints them.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the SUMO file makers the tests use (sumo_helpers.py)

from cosim.master import RunOptions, run_scenario  # noqa: E402
from cosim.scenario import scenario_from_dict  # noqa: E402
from cosim.world.sumo_import import import_net, import_sumocfg  # noqa: E402

from sumo_helpers import grid_demand, grid_net, side_offsets_m, write_sumocfg  # noqa: E402


def run(map_dir, checkpoints, end_deg, out, observer=None, **sections):
    sc = scenario_from_dict({"name": "bench", "map": str(map_dir), "simulation": {"end_time_s": 200.0},
                             "route": {"checkpoints": checkpoints, "end_heading_deg": end_deg}, **sections})
    t0 = time.perf_counter()
    res = run_scenario(sc, out.parent, RunOptions(transport="inprocess", out=out, progress=False, plots=False,
                                                  animation=False, tick_observer=observer))
    log = np.genfromtxt(out / "log.csv", delimiter=",", names=True, usecols=(2, 3, 4, 6))
    return res.summary, log, time.perf_counter() - t0


def figures(s) -> str:
    return (f"goal {s['reached_goal']}, {s['distance_driven_m']:.1f} m in {s['sim_time_s']:.1f} s, contacts "
            f"{len(s['contacts'])}, lane offset rms {s['lane_offset_rms_m']:.3f} m max {s['lane_offset_max_m']:.3f} m")


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="sumo-material-") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        folder = grid_demand(tmp / "cfg")
        t_files = time.perf_counter() - t0
        cfg = import_sumocfg(write_sumocfg(folder), "demo", out_root=tmp / "out")
        print(f"configuration: files made by netgenerate + randomTrips in {t_files:.2f} s; "
              f"import sumocfg {cfg.total_s:.2f} s ({cfg.grid.width} x {cfg.grid.height} cells)")
        seen: dict[str, set] = {"v": set(), "p": set()}
        view: dict = {}

        def watch(master, tick, phase):
            if phase == "traffic":
                seen["v"].update(master.snapshot.vehicle_ids)
                seen["p"].update(master.snapshot.person_ids)
                if tick == 0:
                    view.update(dt=master.bridge.api.simulation.getDeltaT(),
                                program=master.bridge.api.trafficlight.getProgram("B1"))

        s, _, wall = run(cfg.map_dir, [[20.0, 98.4], [180.0, 98.4]], 0.0, tmp / "run_cfg", watch,
                         traffic={"vehicles_per_hour": 300.0}, simulation={"seed": 7})
        print(f"  run ({wall:.1f} s wall): {figures(s)}")
        print(f"  traffic met: {sum(v.startswith('cfgcar') for v in seen['v'])} of the configuration's cars, "
              f"{sum(p.startswith('cfgped') for p in seen['p'])} of its walkers, "
              f"{sum(v.startswith('veh') for v in seen['v'])} of the scenario's own cars; SUMO step "
              f"{view['dt']} s (config 0.5 s), B1 program {view['program']!r}")

        left = import_net(grid_net(tmp / "left.net.xml", "--lefthand"), "left", out_root=tmp / "out")
        print(f"left-hand grid: import net {left.total_s:.2f} s, {left.traffic_side.reason}")
        others: list = []

        def watch_traffic(master, tick, phase):
            snap = master.snapshot
            if phase == "traffic" and len(snap.vehicle_ids) and tick % 10 == 0:
                fp = np.asarray(snap.vehicle_footprints)
                front, rear = 0.5 * (fp[:, 0] + fp[:, 1]), 0.5 * (fp[:, 2] + fp[:, 3])
                d = front - rear
                others.extend(zip(*(0.5 * (front + rear)).T, np.arctan2(d[:, 1], d[:, 0]), snap.vehicle_speed))

        s, log, wall = run(left.map_dir, [[20.0, 101.6], [101.6, 50.0], [180.0, 1.6]], 0.0, tmp / "run_left",
                           watch_traffic, traffic={"vehicles_per_hour": 300.0, "persons_per_hour": 200.0})
        side = side_offsets_m(left.net_file, np.column_stack([log["x_m"], log["y_m"]]), log["theta_rad"],
                              log["v_mps"])
        o = np.asarray(others, float)
        theirs = side_offsets_m(left.net_file, o[:, :2], o[:, 2], o[:, 3])
        print(f"  run ({wall:.1f} s wall): {figures(s)}")
        print(f"  side of the road axis, left +: car median {np.median(side):+.2f} m (min {side.min():+.2f}, "
              f"{len(side)} samples), SUMO cars median {np.median(theirs):+.2f} m "
              f"({100 * np.mean(theirs > 0):.0f} % on the left, {len(theirs)} samples)")

        two = import_net(grid_net(tmp / "left2.net.xml", "--lefthand", car_lanes=2), "left2", out_root=tmp / "out")
        s, log, wall = run(two.map_dir, [[15.0, 104.8], [104.8, 20.0]], -90.0, tmp / "run_two")
        east = (log["y_m"] > 95.0) & (log["x_m"] < 90.0)
        y85 = float(np.interp(85.0, log["x_m"][east], log["y_m"][east]))
        print(f"two lanes, left-hand ({wall:.1f} s wall): {figures(s)}; y at x = 85 m before the right turn "
              f"{y85:.2f} m (inner lane 101.6, outer 104.8)")


if __name__ == "__main__":
    main()
