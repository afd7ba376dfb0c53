"""The `junctions` map: a small OSM extract of our own for the traffic-situation scenarios, and its import.

A secondary road west-east (y = 0, x = 0..400 m) with a zebra crossing at x = 100 m, crossed at x = 200 m
by a residential road south-north (the minor road of a priority junction), which ends north in a
roundabout (radius 20 m, centre (200, 160) m) with arms east, north and west. Sidewalks on both sides.
The zebra is made a prioritised crossing after the import (netconvert gives OSM crossings none: persons
would wait for cars there), by a second netconvert pass over the built net (``ZEBRA_CONNECTIONS``).
Coordinates are metres on a local tangent plane at (38.7368 N, 9.1398 W); the import's world frame is
SUMO's (netconvert's offset), so scenarios use the imported net's coordinates.

    .venv/bin/python maps/make_junctions.py       # writes the extract to a temporary folder and imports it
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAT0, LON0 = 38.7368, -9.1398
RADIUS_M, CENTRE = 20.0, (200.0, 160.0)


def nodes_and_ways():
    nodes = {1: (0, 0, {}), 2: (100, 0, {"highway": "crossing", "crossing": "zebra"}), 3: (200, 0, {}),
             4: (400, 0, {}), 5: (200, -150, {}), 6: (200, 110, {}),
             30: (330, 160, {}), 31: (200, 280, {}), 32: (70, 160, {})}
    ring = []
    for i in range(16):  # counter-clockwise from the south (right-hand traffic), a node every 22.5 deg
        a = -math.pi / 2 + i * math.pi / 8
        nodes[10 + i] = (CENTRE[0] + RADIUS_M * math.cos(a), CENTRE[1] + RADIUS_M * math.sin(a), {})
        ring.append(10 + i)
    road = {"sidewalk": "both"}
    ways = [(100, [1, 2, 3, 4], {"highway": "secondary", "name": "Main Road", **road}),
            (101, [5, 3, 6, 10], {"highway": "residential", "name": "Side Street", **road}),
            (102, ring + [ring[0]], {"highway": "residential", "junction": "roundabout", "name": "Ring", **road}),
            (103, [14, 30], {"highway": "residential", **road}),
            (104, [18, 31], {"highway": "residential", **road}),
            (105, [22, 32], {"highway": "residential", **road})]
    return nodes, ways


def osm_text() -> str:
    from cosim.world.osm_writer import osm_xml

    nodes, ways = nodes_and_ways()
    return osm_xml(nodes, ways, (LAT0, LON0), generator="gnc-cosim maps/make_junctions.py")


#: the zebra at node 2 (both directions of the crossing): persons have priority over cars there
ZEBRA_CONNECTIONS = """<connections>
    <crossing node="2" edges="100#1 -100#1" priority="true" width="4"/>
    <crossing node="2" edges="-100#0 100#0" priority="true" width="4"/>
</connections>
"""


def main() -> int:
    sys.path.insert(0, str(ROOT))
    from cosim.world.osm import import_osm
    from cosim.world.sumo_tools import run_netconvert

    with tempfile.TemporaryDirectory() as tmp:
        osm = Path(tmp) / "junctions.osm"
        osm.write_text(osm_text())
        r = import_osm(osm, "junctions", resolution_m=0.2, out_root=ROOT)
        zebra = Path(tmp) / "zebra.con.xml"
        zebra.write_text(ZEBRA_CONNECTIONS)
        run_netconvert(["-s", r.net_file, "-x", zebra], r.net_file, what="junctions net with its zebra",
                       header_options=["--sumo-net-file junctions.net.xml", "--connection-files zebra.con.xml"])
    print(f"wrote {r.net_file} and {r.map_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
