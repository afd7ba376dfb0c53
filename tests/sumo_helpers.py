"""Small OSM extracts authored for the SUMO tests (built in tmp_path, never committed as data).

The crossroads map: a signalised four-arm junction (node 1) at the origin of the local frame, a
marked mid-block crossing 60 m west of it, a residential road east to a T junction (node 6) guarded
by a stop sign at node 9, and a 10 km/h service road through node 6.
"""

from __future__ import annotations

import math
from pathlib import Path

LAT0, LON0 = 38.7368, -9.1398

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


def local_to_latlon(x: float, y: float) -> tuple[float, float]:
    lat = LAT0 + y / 111320.0
    lon = LON0 + x / (111320.0 * math.cos(math.radians(LAT0)))
    return lat, lon


def osm_xml(nodes: dict[int, tuple[float, float, dict[str, str]]], ways) -> str:
    lat_lon = {i: local_to_latlon(x, y) for i, (x, y, _) in nodes.items()}
    lats = [v[0] for v in lat_lon.values()]
    lons = [v[1] for v in lat_lon.values()]
    out = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="gnc-cosim tests">',
           f'<bounds minlat="{min(lats):.7f}" minlon="{min(lons):.7f}" maxlat="{max(lats):.7f}" maxlon="{max(lons):.7f}"/>']
    for i, (_, _, tags) in nodes.items():
        la, lo = lat_lon[i]
        t = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        out.append(f'<node id="{i}" version="1" lat="{la:.8f}" lon="{lo:.8f}">{t}</node>')
    for i, nds, tags in ways:
        body = "".join(f'<nd ref="{n}"/>' for n in nds) + "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        out.append(f'<way id="{i}" version="1">{body}</way>')
    out.append("</osm>")
    return "\n".join(out) + "\n"


def write_crossroads_osm(folder: Path, name: str = "crossroads.osm") -> Path:
    p = Path(folder) / name
    p.write_text(osm_xml(CROSSROADS_NODES, CROSSROADS_WAYS))
    return p


def write_straight_osm(folder: Path, length_m: float = 400.0, name: str = "straight.osm") -> Path:
    """A straight two-way residential road along +x (no sidewalks) with a side road north at its far end.

    (netconvert drops a road with no junction, hence the side road.)
    """
    nodes = {1: (0.0, 0.0, {}), 2: (length_m, 0.0, {}), 3: (length_m + 50.0, 0.0, {}), 4: (length_m, 60.0, {})}
    ways = [(100, [1, 2, 3], {"highway": "residential", "sidewalk": "no"}),
            (101, [2, 4], {"highway": "residential", "sidewalk": "no"})]
    p = Path(folder) / name
    p.write_text(osm_xml(nodes, ways))
    return p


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
