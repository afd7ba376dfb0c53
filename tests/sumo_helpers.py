"""Small OSM extracts authored for the SUMO tests (built in tmp_path, never committed as data).

The crossroads map: a signalised four-arm junction (node 1) at the origin of the local frame, a
marked mid-block crossing 60 m west of it, a residential road east to a T junction (node 6) guarded
by a stop sign at node 9, and a 10 km/h service road through node 6.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from cosim.world.osm_writer import DEFAULT_ORIGIN_LATLON, local_to_latlon, osm_xml  # noqa: F401 (re-exported for the tests)

LAT0, LON0 = DEFAULT_ORIGIN_LATLON

#: node id -> (x east m, y north m, tags), metres from (LAT0, LON0) on a local tangent plane
CROSSROADS_NODES: dict[int, tuple[float, float, dict[str, str]]] = {
    1: (0, 0, {"highway": "traffic_signals"}),
    2: (-150, 0, {}), 3: (150, 0, {}), 4: (0, 150, {}), 5: (0, -150, {}),
    6: (300, 0, {}), 7: (300, 150, {}), 8: (300, -150, {}),
    9: (285, 0, {"highway": "stop"}),
    10: (-60, 0, {"highway": "crossing", "crossing": "marked"}),
}
CROSSROADS_WAYS: list[tuple[int, list[int], dict[str, str]]] = [
    (100, [2, 10, 1, 3], {"highway": "residential", "name": "West Street", "sidewalk": "both"}),
    (101, [3, 9, 6], {"highway": "residential", "sidewalk": "both"}),
    (102, [5, 1, 4], {"highway": "residential", "sidewalk": "both"}),
    (103, [8, 6, 7], {"highway": "service", "maxspeed": "10"}),
]


def write_crossroads_osm(folder: Path, name: str = "crossroads.osm") -> Path:
    p = Path(folder) / name
    p.write_text(osm_xml(CROSSROADS_NODES, CROSSROADS_WAYS))
    return p


def write_straight_osm(folder: Path, length_m: float = 400.0, name: str = "straight.osm",
                       origin: tuple[float, float] = (LAT0, LON0)) -> Path:
    """A straight two-way residential road along +x (no sidewalks) with a side road north at its far end.

    (netconvert drops a road with no junction, hence the side road.)
    """
    nodes = {1: (0.0, 0.0, {}), 2: (length_m, 0.0, {}), 3: (length_m + 50.0, 0.0, {}), 4: (length_m, 60.0, {})}
    ways = [(100, [1, 2, 3], {"highway": "residential", "sidewalk": "no"}),
            (101, [2, 4], {"highway": "residential", "sidewalk": "no"})]
    p = Path(folder) / name
    p.write_text(osm_xml(nodes, ways, origin))
    return p


# --------------------------------------------------------------------------- SUMO's own tools
def netgenerate(out: Path, *args: str) -> Path:
    """Run SUMO's netgenerate (of the installed eclipse-sumo) writing ``out``."""
    from cosim.world.sumo_tools import sumo_binary

    subprocess.run([str(sumo_binary("netgenerate")), *args, "-o", str(out)], check=True, capture_output=True)
    return Path(out)


def grid_net(out: Path, *extra: str, car_lanes: int = 1) -> Path:
    """A 3 x 3 netgenerate grid, 100 m blocks (200 m x 200 m), ``car_lanes`` each way, sidewalks and crossings,
    every junction signalised. Junction names: A0 (0, 0) ... C2 (200, 200); the centre is B1."""
    return netgenerate(out, "--grid", "--grid.number", "3", "--grid.length", "100",
                       "--default.lanenumber", str(car_lanes),
                       "--sidewalks.guess", "--crossings.guess", "--default-junction-type", "traffic_light",
                       "--seed", "1", *extra)


def random_trips(net: Path, out: Path, *args: str) -> Path:
    """Run SUMO's tools/randomTrips.py (found through SUMO_HOME) on ``net``; its trips file is ``out``."""
    from cosim.world.sumo_tools import sumo_home

    script = sumo_home() / "tools" / "randomTrips.py"
    subprocess.run([sys.executable, str(script), "-n", str(net), "-o", str(out), *args], check=True,
                   capture_output=True, cwd=Path(out).parent)
    return Path(out)


#: a TLS program for the grid's centre junction B1 (programID "cfg": shorter phases than netgenerate's)
CENTRE_TLS_PROGRAM = """<additional>
    <tlLogic id="B1" type="static" programID="cfg" offset="0">
        <phase duration="12" state="gGggrrrrgGggrrrrrGrG"/>
        <phase duration="3"  state="gGggrrrrgGggrrrrrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrrrrrr"/>
        <phase duration="12" state="rrrrgGggrrrrgGggGrGr"/>
        <phase duration="3"  state="rrrrgGggrrrrgGggrrrr"/>
        <phase duration="3"  state="rrrryyyyrrrryyyyrrrr"/>
    </tlLogic>
</additional>
"""


def grid_demand(folder: Path, end_s: float = 120.0) -> Path:
    """SUMO material for :func:`grid_net`, made with SUMO's tools in ``folder``: grid.net.xml, cars.rou.xml
    (randomTrips + duarouter, ids cfgcar*, one every 4 s), walks.rou.xml (walkers cfgped*, one every 8 s)
    and tls.add.xml (:data:`CENTRE_TLS_PROGRAM`). Returns the folder."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    net = grid_net(folder / "grid.net.xml")
    random_trips(net, folder / "trips.xml", "-r", str(folder / "cars.rou.xml"), "-e", f"{end_s:g}", "-p", "4",
                 "--seed", "3", "--prefix", "cfgcar")
    random_trips(net, folder / "walks.rou.xml", "--pedestrians", "-e", f"{end_s:g}", "-p", "8", "--seed", "4",
                 "--prefix", "cfgped")
    (folder / "tls.add.xml").write_text(CENTRE_TLS_PROGRAM)
    return folder


def write_sumocfg(folder: Path, routes: str = "cars.rou.xml,walks.rou.xml", additional: str = "tls.add.xml",
                  net: str | None = "grid.net.xml", name: str = "demo.sumocfg") -> Path:
    """A SUMO configuration in ``folder`` naming those files, with a step length (0.5 s), seed (42), begin/end
    and one processing option of its own."""
    net_line = f'<net-file value="{net}"/>' if net else ""
    p = Path(folder) / name
    p.write_text(f"""<configuration>
    <input>{net_line}<route-files value="{routes}"/><additional-files value="{additional}"/></input>
    <time><begin value="0"/><end value="300"/><step-length value="0.5"/></time>
    <random_number><seed value="42"/></random_number>
    <processing><time-to-teleport value="100"/></processing>
</configuration>
""")
    return p


def side_offsets_m(net_file, log_xy, log_theta, log_v, junction_clearance_m=12.0):
    """Signed distance of the car from the road's axis (node to node), left of its heading positive,
    for samples under way and clear of every junction."""
    from cosim.world.net_lanes import read_net

    net = read_net(net_file)
    axes = [(np.asarray(e.getFromNode().getCoord(), float), np.asarray(e.getToNode().getCoord(), float))
            for e in net.getEdges() if not e.getFunction()]
    nodes = np.array([n.getCoord() for n in net.getNodes()], float)
    out = []
    for (x, y), th, v in zip(log_xy, log_theta, log_v):
        p = np.array([x, y])
        if v < 1.0 or np.min(np.hypot(*(nodes - p).T)) < junction_clearance_m:
            continue
        feet = []
        for a, b in axes:
            d = b - a
            t = np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0)
            feet.append(a + t * d)
        foot = min(feet, key=lambda f: float(np.hypot(*(p - f))))
        heading = np.array([np.cos(th), np.sin(th)])
        r = p - foot
        out.append(float(heading[0] * r[1] - heading[1] * r[0]))
    return np.array(out)


def write_grid_net_map(root: Path, name: str, blocks: int, block_m: float, resolution_m: float = 0.2) -> Path:
    """A street grid made with SUMO's netgenerate (``blocks`` x ``blocks`` blocks of ``block_m``, one lane a
    direction) as a map of ``root``: sumo_nets/NAME/NAME.net.xml and maps/NAME/ written as tiles (as an
    import writes them). Returns the map folder."""
    import subprocess

    from cosim.world.net_raster import RasterOptions, rasterise_net
    from cosim.world.sumo_tools import sumo_binary

    net_dir = root / "sumo_nets" / name
    net_dir.mkdir(parents=True, exist_ok=True)
    net_file = net_dir / f"{name}.net.xml"
    subprocess.run([str(sumo_binary("netgenerate")), "--grid", "--grid.number", str(blocks + 1),
                    "--grid.length", str(block_m), "--default.lanenumber", "1", "--output-file", str(net_file)],
                   check=True, capture_output=True)
    map_dir = root / "maps" / name
    grid = rasterise_net(net_file, RasterOptions(resolution_m=resolution_m), name=name, tiles_dir=map_dir)
    grid.save(map_dir)
    return map_dir


# --------------------------------------------------------------------------- drawn maps
def write_rect_drawing(folder: Path, size_m: float, roads: dict[str, tuple[float, float, float, float]],
                       resolution_m: float = 0.2, **marks) -> Path:
    """``folder/drawing.json``: a drawn map ``size_m`` square whose roads (and ``marks``: kind -> list of
    {"id", "rect", ...} entries, e.g. traffic_lights) are axis-aligned rectangles (x0, y0, x1, y1) in world
    metres. ``marks`` may also give ``two_points`` (a georeference: [(x, y, lat, lon), (x, y, lat, lon)])."""
    import json

    h = int(round(size_m / resolution_m))

    def px(x, y):
        return [x / resolution_m, h - 1 - y / resolution_m]

    def rect(x0, y0, x1, y1):
        return [px(x0, y0), px(x1, y0), px(x1, y1), px(x0, y1)]

    scale: dict = {"metres_per_pixel": resolution_m}
    two_points = marks.pop("two_points", None)
    if two_points:
        scale["two_points"] = [{"px": px(x, y), "lat_deg": lat, "lon_deg": lon} for x, y, lat, lon in two_points]
    d = {"format": "gnc-cosim-drawing", "format_version": 1, "name": Path(folder).name,
         "size_px": {"width": h, "height": h}, "scale": scale,
         "roads": [{"id": k, "polygon": rect(*r)} for k, r in roads.items()]}
    for kind, entries in marks.items():
        d[kind] = [{**{k: v for k, v in e.items() if k != "rect"}, "polygon": rect(*e["rect"])} for e in entries]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "drawing.json").write_text(json.dumps(d))
    return folder


def sumolib_street_names(net_file) -> dict[str, list[str]]:
    """Street name -> car edge ids, read straight from the net with sumolib: the reference for the names
    the lane cache keeps (same streets, same edges, same order)."""
    from cosim.world.net_lanes import read_net

    out: dict[str, list[str]] = {}
    for e in read_net(net_file).getEdges(withInternal=False):
        name = (e.getName() or "").strip()
        if name and any(lane.allows("passenger") for lane in e.getLanes()):
            out.setdefault(name, []).append(e.getID())
    return out
