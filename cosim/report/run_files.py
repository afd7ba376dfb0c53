"""A run folder's own files beyond the log: the reference paths and the traffic per tick, and loading a run.

Everything after a run (plots, animation, comparison) reads a run through these, so a figure can be
re-made for any finished or crashed run.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from cosim.report.runlog import read_log
from cosim.scenario import Scenario, load_scenario, resolve_map_dir
from cosim.world.grid import OccupancyGrid

PATHS_FILE = "plan_paths.csv"

def write_paths(out_dir: Path, paths: list) -> Path:
    """The reference paths of the run (the plan, then each replan) with the tick they took over."""
    p = Path(out_dir) / PATHS_FILE
    with open(p, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["path", "start_tick", "x_m", "y_m", "heading_rad"])
        for i, (tick, path) in enumerate(paths):
            for (x, y), h in zip(np.asarray(path.xy, float), np.asarray(path.heading, float)):
                w.writerow([i, tick, repr(float(x)), repr(float(y)), repr(float(h))])
    return p



TRAFFIC_FILE = "traffic.npz"


def write_traffic(out_dir: Path, frames: list) -> Path:
    """Other vehicles' footprints, persons and light colours per tick (for the animation and the export), as
    flat arrays with tick indices. A frame is (tick, footprints (V, 4, 2), persons (P, 2)[, {zone: 'r'|'y'|'g'}])."""
    ticks = np.array([f[0] for f in frames], np.int64)
    nv = np.array([len(f[1]) for f in frames], np.int64)
    npers = np.array([len(f[2]) for f in frames], np.int64)
    veh = np.concatenate([np.asarray(f[1], float).reshape(-1, 4, 2) for f in frames]) if nv.sum() else np.zeros((0, 4, 2))
    per = np.concatenate([np.asarray(f[2], float).reshape(-1, 2) for f in frames]) if npers.sum() else np.zeros((0, 2))
    lights = [f[3] if len(f) > 3 else {} for f in frames]
    zones = sorted({int(z) for d in lights for z in d})
    # one letter per (tick, light zone): r, y, g, or '-' when SUMO gave none that tick
    states = np.array([[d.get(z, "-")[:1] for z in zones] for d in lights], dtype="<U1").reshape(len(frames), len(zones))
    p = Path(out_dir) / TRAFFIC_FILE
    np.savez_compressed(p, ticks=ticks, n_vehicles=nv, n_persons=npers, vehicles=veh, persons=per,
                        light_zones=np.array(zones, np.int64), light_states=states)
    return p


def read_traffic(out_dir: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """tick -> (vehicle footprints (V, 4, 2), person positions (P, 2)); empty when the run kept none."""
    p = Path(out_dir) / TRAFFIC_FILE
    if not p.is_file():
        return {}
    d = np.load(p)
    # each d[...] reads (and inflates) the array again: once each, not once per tick
    vehicles, persons, ticks = d["vehicles"], d["persons"], d["ticks"]
    iv = np.concatenate([[0], np.cumsum(d["n_vehicles"])])
    ip = np.concatenate([[0], np.cumsum(d["n_persons"])])
    return {int(t): (vehicles[iv[i]:iv[i + 1]], persons[ip[i]:ip[i + 1]]) for i, t in enumerate(ticks)}


def read_light_states(out_dir: Path) -> dict[int, dict[int, str]]:
    """tick -> {light zone index: 'r' | 'y' | 'g'} as SUMO showed them; empty when the run kept none
    (no net, no animation, or a run folder written before the lights were kept)."""
    p = Path(out_dir) / TRAFFIC_FILE
    if not p.is_file():
        return {}
    d = np.load(p)
    if "light_zones" not in d.files:
        return {}
    zones = [int(z) for z in d["light_zones"]]
    return {int(t): {z: str(s) for z, s in zip(zones, row) if s != "-"}
            for t, row in zip(d["ticks"], d["light_states"])}


def read_paths(out_dir: Path) -> list[tuple[int, np.ndarray]]:
    p = Path(out_dir) / PATHS_FILE
    if not p.is_file():
        return []
    rows = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    out = []
    for i in np.unique(rows[:, 0]).astype(int):
        sel = rows[:, 0] == i
        out.append((int(rows[sel, 1][0]), rows[sel][:, 2:4]))
    return out




def load_zone_names(out_dir: Path) -> dict[int, str]:
    """Zone index -> name of the run's map, from its grid.json alone (no grid image: fast on any map)."""
    import json

    from cosim.world.grid import GRID_JSON

    sc = load_scenario(Path(out_dir) / "scenario.toml")
    meta = json.loads((resolve_map_dir(sc, Path(out_dir)) / GRID_JSON).read_text())
    return {int(z["index"]): str(z.get("name") or "") for z in meta.get("zones") or []}


#: around the driven path, the plans and the checkpoints: the part of an imported map the pictures read
REPORT_WINDOW_MARGIN_M = 60.0


def load_run(out_dir: Path) -> tuple[Scenario, OccupancyGrid, dict[str, np.ndarray], list[tuple[int, np.ndarray]]]:
    """(scenario, map grid, log columns, reference paths) of a run folder."""
    sc = load_scenario(out_dir / "scenario.toml")
    grid = OccupancyGrid.load(resolve_map_dir(sc, out_dir))  # the run's copy keeps its paths absolute
    log, paths = read_log(out_dir / "log.csv"), read_paths(out_dir)
    if grid.tiled:  # an imported map: only the window the pictures show is read
        pts = [np.stack([log["x_m"], log["y_m"]], axis=-1)] + [xy for _, xy in paths]
        pts.append(np.asarray(sc.route.checkpoints, float).reshape(-1, 2))
        grid = grid.around(np.concatenate(pts), REPORT_WINDOW_MARGIN_M)
    return sc, grid, log, paths
