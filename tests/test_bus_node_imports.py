"""A node process loads the part it runs, not the other three: each node set up for real in a fresh Python,
then what it imported and its peak memory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: heavy packages by top-level name
HEAVY = ("numba", "cv2", "filterpy", "sumolib", "matplotlib", "fmpy", "libsumo", "pandas", "pyarrow")

SETUP = r"""
import json, sys
import numpy as np
from pathlib import Path
from cosim.bus import codec
from cosim.bus.messages import GridFiles, NodeSetup
from cosim.bus.nodes import make_node
from cosim.bus.zenoh_node import serve_node
from cosim.scenario import load_scenario, resolve_map_dir, scenario_to_dict
from cosim.world.state import ReferencePath

name = sys.argv[1]
sc_file = Path("scenarios/campus_lights_stops.toml").resolve()
sc = load_scenario(sc_file)
x = np.linspace(0.0, 20.0, 401) + sc.route.checkpoints[0][0]
xy = np.stack([x, np.full_like(x, sc.route.checkpoints[0][1])], axis=1)
path = ReferencePath(xy=xy, heading=np.zeros(len(x)), curvature=np.zeros(len(x)), s_m=x - x[0])
grid = GridFiles(str(resolve_map_dir(sc, sc_file.parent)))
extra = {"guidance": dict(grid=grid), "sensors": dict(grid=grid, path=path),
         "navigation": dict(grid=None, path=path, initial_pose=(float(x[0]), float(xy[0, 1]), 0.0)),
         "control": dict(grid=None, path=path, stp=0.02)}[name]
setup = codec.roundtrip(NodeSetup(scenario=scenario_to_dict(sc), scenario_dir=str(sc_file.parent), **extra))
node = make_node(name)
node.setup(setup)
if name == "navigation":  # a tick's readings, decoded as the bus hands them over, and one estimate
    from cosim.navigation import SensorReadings
    readings = SensorReadings(tick=0, time_s=0.0, gps_xy=xy[0].copy(), gps_time_s=0.0, compass_rad=0.0,
                              odometry_increment_m=0.0, visual_heading_increment_rad=0.0, energy_J=1e6,
                              speed_mps=0.0)
    est = node.step(0, codec.decode(codec.encode(readings)))
    assert abs(est.x - xy[0, 0]) < 5.0
heavy = sorted({m.split(".")[0] for m in sys.modules} & set(sys.argv[2].split(",")))
stats = "scipy.stats" in sys.modules
status = {l.split(":")[0]: int(l.split()[1]) / 1024 for l in open("/proc/self/status") if l.startswith(("VmHWM", "RssFile"))}
print(json.dumps({"heavy": heavy, "scipy_stats": stats, "peak_mb": status["VmHWM"],
                  "peak_private_mb": status["VmHWM"] - status["RssFile"]}))
"""


def _set_up(name: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", SETUP, name, ",".join(HEAVY)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


#: (node, heavy packages it needs, does it need scipy.stats, bound on its private peak in MB): measured 58, 37
#: and 68-72 MB set up. The private peak leaves out the pages of shared libraries and mapped files, which are
#: shared between the processes and count more or less by the state of the page cache (a fresh venv's pages
#: count 80 MB more for the same imports); the whole peak is held to the issue's 300 MB per node.
@pytest.mark.parametrize("name, allowed, stats, private_mb", [
    ("sensors", {"numba", "cv2"}, False, 100.0),    # grid sensors (numba) and the dynamic layer (OpenCV)
    ("navigation", set(), False, 60.0),             # the fast EKF: filterpy (and its scipy.stats) only for its cores
    ("control", {"numba"}, False, 110.0),
])
def test_a_node_loads_only_its_part(name, allowed, stats, private_mb):
    got = _set_up(name)
    assert set(got["heavy"]) <= allowed, got
    assert got["scipy_stats"] is stats, got
    assert got["peak_private_mb"] < private_mb, got
    assert got["peak_mb"] < 300.0, got
