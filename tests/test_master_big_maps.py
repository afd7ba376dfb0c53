"""Maps whose size does not matter: nodes get the map's folder, never a grid by value, and the master's
peak memory above SUMO's own does not grow with the map's area."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

from cosim.bus import codec
from cosim.bus.messages import GridFiles, GridMessage, NodeSetup
from cosim.bus.nodes import make_node
from cosim.bus.transport import InProcessTransport
from cosim.master import Master, RunOptions
from cosim.scenario import load_scenario

from sumo_helpers import write_grid_net_map

ROOT = Path(__file__).resolve().parent.parent


def _lane_pose(net_file: Path, edge_id: str) -> tuple[float, float, float]:
    """Middle of an edge's lane: x, y, heading (deg)."""
    from sumolib.geomhelper import positionAtShapeOffset

    from cosim.world.net_lanes import read_net

    lane = read_net(net_file).getEdge(edge_id).getLanes()[0]
    s = 0.5 * lane.getLength()
    x, y = positionAtShapeOffset(lane.getShape(), s)
    x2, y2 = positionAtShapeOffset(lane.getShape(), s + 1.0)
    return x, y, math.degrees(math.atan2(y2 - y, x2 - x))


def street_grid_scenario(root: Path, name: str, blocks: int, block_m: float) -> Path:
    """A tiled street-grid map and a scenario from one street to another two blocks away."""
    write_grid_net_map(root, name, blocks, block_m)
    net = root / "sumo_nets" / name / f"{name}.net.xml"
    sx, sy, sh = _lane_pose(net, "A0A1")
    gx, gy, gh = _lane_pose(net, "B1C1")
    (root / "scenarios").mkdir(exist_ok=True)
    sc = root / "scenarios" / f"{name}.toml"
    sc.write_text(f'''name = "{name}"
map = "../maps/{name}"
[route]
checkpoints = [[{sx}, {sy}], [{gx}, {gy}]]
start_heading_deg = {sh}
end_heading_deg = {gh}
[traffic]
vehicles_per_hour = 0.0
persons_per_hour = 0.0
[controller]
stp = 0.02
''')
    return sc


class RecordingTransport(InProcessTransport):
    """The in-process transport, keeping what each node was set up with."""

    def __init__(self) -> None:
        self.made = {name: make_node(name) for name in ("guidance", "sensors", "navigation", "control")}
        super().__init__(nodes=self.made)
        self.setups: dict[str, NodeSetup] = {}

    def setup(self, name, config):
        self.setups[name] = config
        return super().setup(name, config)


def test_nodes_get_the_maps_folder_never_the_grid(tmp_path):
    sc_file = street_grid_scenario(tmp_path, "streets", blocks=3, block_m=100.0)
    sc = load_scenario(sc_file)
    transport = RecordingTransport()
    master = Master(sc, sc_file.parent, transport, tmp_path / "run",
                    RunOptions(progress=False, plots=False, animation=False, max_ticks=30))
    result = master.run()
    assert result.summary["error"] is None and result.summary["ticks"] == 30
    assert master.grid.tiled
    setups = transport.setups
    assert set(setups) == {"guidance", "sensors", "navigation", "control"}
    for name in ("guidance", "sensors"):
        assert isinstance(setups[name].grid, GridFiles)
        assert Path(setups[name].grid.map_dir).resolve() == (tmp_path / "maps" / "streets").resolve()
    assert setups["navigation"].grid is None and setups["control"].grid is None
    # what travels is a path, not cells: the sensors' set-up is the path and the scenario
    assert not any(isinstance(v, GridMessage) for s in setups.values() for v in vars(s).values())
    sensors = codec.encode(setups["sensors"])
    assert len(sensors) < 100 * 1024 + 64 * len(setups["sensors"].path.xy)
    # the master and its nodes share one grid, read window by window
    assert transport.made["sensors"].suite.grid is master.grid and transport.made["guidance"].grid is master.grid
    assert master.grid.codes.cells_read < 0.1 * master.grid.codes.size


def test_a_node_elsewhere_gets_only_the_window_near_the_route(tmp_path):
    sc_file = street_grid_scenario(tmp_path, "streets", blocks=6, block_m=100.0)
    from cosim.world.grid import OccupancyGrid

    grid = OccupancyGrid.load(tmp_path / "maps" / "streets")
    sc = load_scenario(sc_file)
    import numpy as np

    cps = np.asarray(sc.route.checkpoints, float)
    msg = GridMessage.from_grid(grid.around(cps, 60.0))
    window = codec.roundtrip(msg).to_grid()
    assert window.codes.size < 0.15 * grid.codes.size
    r0, r1, c0, c1 = grid.window_cells(*(cps.min(axis=0) - 60.0), *(cps.max(axis=0) + 60.0))
    assert np.array_equal(window.codes, grid.codes[r0:r1, c0:c1])
    assert np.array_equal(window.lookup(cps), grid.lookup(cps))


def _peaks(sc_file: Path) -> dict:
    """Master peak of a short in-process run, and libsumo's alone on the same net, each in a fresh Python."""
    net = sc_file.parent.parent / "sumo_nets" / sc_file.stem / f"{sc_file.stem}.net.xml"
    run = f"""
import json
from pathlib import Path
from cosim.master import RunOptions, run_scenario
from cosim.scenario import load_scenario
sc = load_scenario({str(sc_file)!r})
run_scenario(sc, Path({str(sc_file.parent)!r}), RunOptions(transport="inprocess", out=Path({str(sc_file.parent / 'run')!r}),
             progress=False, plots=False, animation=False, max_ticks=20, stp_cache=False))
print(json.dumps(int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])))
"""
    sumo = f"""
import json, libsumo
libsumo.start(["sumo", "-n", {str(net)!r}, "--no-step-log", "--no-warnings"])
libsumo.simulationStep()
libsumo.close()
print(json.dumps(int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])))
"""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = {}
    for key, code in (("master_kb", run), ("libsumo_kb", sumo)):
        p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        out[key] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


def test_master_memory_above_sumo_does_not_grow_with_the_maps_area(tmp_path):
    small = street_grid_scenario(tmp_path / "s", "small", blocks=2, block_m=100.0)   # 0.2 km: 1 M cells
    large = street_grid_scenario(tmp_path / "l", "large", blocks=8, block_m=150.0)   # 1.2 km: 37 M cells
    ps, pl = _peaks(small), _peaks(large)
    above_small = (ps["master_kb"] - ps["libsumo_kb"]) / 1024
    above_large = (pl["master_kb"] - pl["libsumo_kb"]) / 1024
    # the large grid held whole would be 37 M cells of codes + 74 MB of zone index = 110 MB
    assert above_large - above_small < 40.0, (above_small, above_large)


def test_the_lanes_of_a_net_come_from_the_cache_once_read(tmp_path, monkeypatch):
    import dataclasses

    import numpy as np

    from cosim import lane_cache, paths
    from cosim.world.lane_network import load_lane_network

    monkeypatch.setattr(paths, "RUNS_DIR", tmp_path / "runs")
    net = paths.SUMO_NETS_DIR / "campus" / "campus.net.xml"
    first = lane_cache.cached_lane_network(net)
    cache_file = lane_cache.lane_cache_file(net)
    assert cache_file.is_file()
    monkeypatch.setattr(lane_cache, "load_lane_network", lambda f: (_ for _ in ()).throw(AssertionError("parsed")))
    again = lane_cache.cached_lane_network(net)
    fresh = load_lane_network(net)
    for f in dataclasses.fields(fresh):
        a, b, c = getattr(first, f.name), getattr(again, f.name), getattr(fresh, f.name)
        if isinstance(c, np.ndarray):
            assert np.array_equal(b, c) and b.dtype == c.dtype and np.array_equal(a, c), f.name
        else:
            assert a == b == c, f.name


class NodesElsewhereTransport(RecordingTransport):
    """The recording transport, taken by the master for one to node processes (what it sends is chosen so)."""

    kind = "zenoh"


def _guidance_lanes_and_path(sc, sc_file: Path, out: Path, transport: RecordingTransport):
    master = Master(sc, sc_file.parent, transport, out, RunOptions(progress=False, plots=False, animation=False,
                                                                    max_ticks=5))
    result = master.run()
    assert result.summary["error"] is None, result.summary["error"]
    return transport.setups["guidance"].lanes, transport.made["guidance"].lanes, master.record.paths[0][1]


def test_a_guidance_node_on_this_machine_reads_the_lanes_from_the_cache_one_elsewhere_gets_them(tmp_path):
    import dataclasses

    import numpy as np

    from cosim.bus.messages import LaneFiles
    from cosim.world.lane_network import LaneNetwork

    sc_file = street_grid_scenario(tmp_path, "streets", blocks=3, block_m=100.0)
    sc = load_scenario(sc_file)
    _, in_process, in_process_path = _guidance_lanes_and_path(sc, sc_file, tmp_path / "a", RecordingTransport())
    sent, here, here_path = _guidance_lanes_and_path(sc, sc_file, tmp_path / "b", NodesElsewhereTransport())
    assert isinstance(sent, LaneFiles)                       # a path, not megabytes of lanes
    assert Path(sent.net_file) == (tmp_path / "sumo_nets" / "streets" / "streets.net.xml").resolve()
    assert len(codec.encode(sent)) < 1024
    for f in dataclasses.fields(LaneNetwork):                # the node read the very lanes the master holds
        a, b = getattr(in_process, f.name), getattr(here, f.name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f.name
    assert np.array_equal(here_path.xy, in_process_path.xy)
    far = dataclasses.replace(sc, transport=dataclasses.replace(sc.transport, external_nodes=["guidance"]))
    sent, _, far_path = _guidance_lanes_and_path(far, sc_file, tmp_path / "c", NodesElsewhereTransport())
    assert isinstance(sent, LaneNetwork)                     # a node elsewhere has no net file to read
    assert np.array_equal(far_path.xy, in_process_path.xy)
